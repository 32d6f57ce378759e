#pragma once
// The viewer's camera: a perspective pinhole given by eye, target and up in the world frame
// (metres), like a laparoscope entering above the work volume and looking down into it.
#include <Eigen/Core>
#include <vector>

namespace lapknot::viewer {

struct CameraSpec {
  Eigen::Vector3d eye = Eigen::Vector3d(0, -0.09, 0.11);  // m; above and in front of the pad
  Eigen::Vector3d target = Eigen::Vector3d(0, 0, 0);      // m; the point at the image centre
  Eigen::Vector3d up = Eigen::Vector3d(0, 0, 1);          // world direction shown as "up" on screen
  double fov_y_deg = 70;                                  // vertical field of view (laparoscopes: 60..80)
  double near_m = 0.002, far_m = 2.0;
};

enum class CameraView { Laparoscope, Top, Side };

// A laparoscope-like camera: 70 degrees, 35 degrees off vertical, looking at `target` from `distance`.
CameraSpec laparoscope_camera(const Eigen::Vector3d& target = Eigen::Vector3d::Zero(), double distance = 0.14);
// A camera that frames `points` (their bounding sphere fills the view with a margin): Top looks
// down -z, Side looks along +y, Laparoscope looks down at 35 degrees. An empty set frames the origin.
CameraSpec framing_camera(const std::vector<Eigen::Vector3d>& points, CameraView view, double fov_y_deg = 70);

// The points of a thread that lie within `reach` of a part of the thread at least `min_index_gap`
// nodes away along it: where it crosses or touches itself, i.e. the knot. Framing these gives a
// close-up of a knot with its long tails cut off. Empty for a thread that touches nowhere.
std::vector<Eigen::Vector3d> self_contact_points(const std::vector<Eigen::Vector3d>& points, double reach,
                                                 int min_index_gap);

// The points a close-up of the knot frames: self_contact_points within 4 diameters of a part at
// least 6 diameters away along the thread (the crossings, not the tails), of those one cluster
// (within 40 diameters, 12 mm of 3-0, of the contact nearest `anchor`, e.g. the pad's marks where
// the knot is tied; without an anchor, of the contact with most neighbours), widened to at least
// `min_radius` about their centre so the picture shows the knot's loops, not one strand. The
// whole thread when it touches itself nowhere (then *found, if given, is set false).
std::vector<Eigen::Vector3d> knot_focus(const std::vector<Eigen::Vector3d>& points, double diameter, double min_radius,
                                        const Eigen::Vector3d* anchor = nullptr, bool* found = nullptr);

// Column-major 4x4 matrices in OpenGL conventions (clip z in -1..1).
Eigen::Matrix4f view_matrix(const CameraSpec& camera);
Eigen::Matrix4f projection_matrix(const CameraSpec& camera, double aspect);

// Where a world point lands in an image of width x height pixels: x from the left, y from the top
// (the row order of a PNG). Returns false when the point is behind the camera.
bool project_to_pixel(const CameraSpec& camera, int width, int height, const Eigen::Vector3d& p_world,
                      Eigen::Vector2d& pixel);

}  // namespace lapknot::viewer
