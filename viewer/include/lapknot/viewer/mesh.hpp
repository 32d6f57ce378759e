#pragma once
// CPU-side triangle meshes for the viewer, built without any GL so they can be tested alone.
//
// Everything the renderer draws (thread, needle, instruments, pad) is appended to one Mesh per
// frame: interleaved position, normal and colour per vertex, so the whole scene is a single
// buffer upload and a single draw call. A Mesh is cleared, not freed, between frames, so its
// vectors keep their capacity and a steady scene allocates nothing after the first frame.
//
// Tubes are swept along a polyline with parallel-transport frames (Bishop frames): each ring's
// normal is the previous ring's normal rotated by the smallest rotation taking the previous
// tangent to the new one. Unlike Frenet frames they are defined on straight pieces and do not
// flip at inflection points, so a knotted thread shows no twisted or pinched sections.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace lapknot::viewer {

struct MeshVertex {
  float position[3];
  float normal[3];  // unit
  float colour[3];  // linear RGB, 0..1
};

struct Mesh {
  std::vector<MeshVertex> vertices;
  std::vector<std::uint32_t> indices;  // triangles, counter-clockwise seen from outside
  // Scratch for append_tube's frames, kept here so that sweeping tubes every frame reuses memory.
  std::vector<Eigen::Vector3d> tangent_scratch, normal_scratch;
  void clear() {
    vertices.clear();
    indices.clear();
  }
};

struct Colour {
  float r = 1, g = 1, b = 1;
};

// A tube of `radius` around `path` with `sides` vertices per ring (>= 3), one ring per path point
// (consecutive duplicate points reuse the previous tangent). With `caps`, each end is closed by a
// flat disc (one centre vertex and one extra ring per end). Paths of fewer than 2 points add
// nothing. Returns the number of vertices added.
std::size_t append_tube(Mesh& mesh, const std::vector<Eigen::Vector3d>& path, double radius, int sides,
                        Colour colour, bool caps = true);
// A capped cylinder between two points.
std::size_t append_cylinder(Mesh& mesh, const Eigen::Vector3d& from, const Eigen::Vector3d& to, double radius,
                            int sides, Colour colour);
// An axis-aligned box (24 vertices so that each face has its own flat normal).
std::size_t append_box(Mesh& mesh, const Eigen::Vector3d& centre, const Eigen::Vector3d& size, Colour colour);
// A flat disc facing `normal`.
std::size_t append_disc(Mesh& mesh, const Eigen::Vector3d& centre, const Eigen::Vector3d& normal, double radius,
                        int sides, Colour colour);

// Unit tangents along a polyline (central differences; an end uses its one neighbour), and
// parallel-transported unit normals perpendicular to them, written into `out` (resized).
void polyline_tangents(const std::vector<Eigen::Vector3d>& path, std::vector<Eigen::Vector3d>& out);
void parallel_transport_normals(const std::vector<Eigen::Vector3d>& tangents, std::vector<Eigen::Vector3d>& out);
inline std::vector<Eigen::Vector3d> polyline_tangents(const std::vector<Eigen::Vector3d>& path) {
  std::vector<Eigen::Vector3d> out;
  polyline_tangents(path, out);
  return out;
}
inline std::vector<Eigen::Vector3d> parallel_transport_normals(const std::vector<Eigen::Vector3d>& tangents) {
  std::vector<Eigen::Vector3d> out;
  parallel_transport_normals(tangents, out);
  return out;
}

// Any unit vector perpendicular to the unit vector `v`.
Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& v);

}  // namespace lapknot::viewer
