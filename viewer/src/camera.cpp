#include "lapknot/viewer/camera.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace lapknot::viewer {
namespace {

constexpr double kDegree = std::numbers::pi / 180;
constexpr double kLaparoscopeTilt = 35 * kDegree;  // from vertical: the scope enters obliquely
constexpr double kKnotClusterDiameters = 40;        // a knot's crossings lie within this of each other

}  // namespace

CameraSpec laparoscope_camera(const Eigen::Vector3d& target, double distance) {
  CameraSpec camera;
  camera.target = target;
  camera.eye = target + distance * Eigen::Vector3d(0, -std::sin(kLaparoscopeTilt), std::cos(kLaparoscopeTilt));
  camera.up = Eigen::Vector3d::UnitZ();
  return camera;
}

CameraSpec framing_camera(const std::vector<Eigen::Vector3d>& points, CameraView view, double fov_y_deg) {
  Eigen::Vector3d low = Eigen::Vector3d::Zero(), high = Eigen::Vector3d::Zero();
  if (!points.empty()) {
    low = high = points.front();
    for (const auto& p : points) {
      low = low.cwiseMin(p);
      high = high.cwiseMax(p);
    }
  }
  const Eigen::Vector3d centre = (low + high) / 2;
  // The bounding sphere must fit the narrower (vertical) field of view, with 15 % margin.
  const double radius = std::max((high - low).norm() / 2, 1e-3);
  const double distance = 1.15 * radius / std::sin(fov_y_deg * kDegree / 2);
  CameraSpec camera;
  camera.fov_y_deg = fov_y_deg;
  camera.target = centre;
  switch (view) {
    case CameraView::Top:
      camera.eye = centre + distance * Eigen::Vector3d::UnitZ();
      camera.up = Eigen::Vector3d::UnitY();
      break;
    case CameraView::Side:
      camera.eye = centre - distance * Eigen::Vector3d::UnitY();
      camera.up = Eigen::Vector3d::UnitZ();
      break;
    case CameraView::Laparoscope:
      camera = laparoscope_camera(centre, distance);
      camera.fov_y_deg = fov_y_deg;
      break;
  }
  camera.near_m = std::max(distance - 2 * radius, distance * 1e-3);
  camera.far_m = distance + 4 * radius;
  return camera;
}

std::vector<Eigen::Vector3d> self_contact_points(const std::vector<Eigen::Vector3d>& points, double reach,
                                                 int min_index_gap) {
  // All pairs: a picture is taken once, and threads have hundreds of nodes, not millions.
  std::vector<Eigen::Vector3d> core;
  const double reach2 = reach * reach;
  const auto n = long(points.size());
  for (long i = 0; i < n; ++i) {
    for (long j = 0; j < n; ++j) {
      if (std::abs(i - j) >= min_index_gap && (points[i] - points[j]).squaredNorm() <= reach2) {
        core.push_back(points[i]);
        break;
      }
    }
  }
  return core;
}

std::vector<Eigen::Vector3d> knot_focus(const std::vector<Eigen::Vector3d>& points, double diameter, double min_radius,
                                        const Eigen::Vector3d* anchor, bool* found) {
  if (found) *found = false;
  if (points.size() < 2) return points;
  const double link = std::max((points[1] - points[0]).norm(), 1e-9);
  const auto contacts = self_contact_points(points, 4 * diameter, std::max(2, int(6 * diameter / link) + 1));
  if (contacts.size() < 2) return points;
  // A thread also touches itself away from the knot (two strands crossing in the air): keep one
  // cluster, the contacts within kKnotClusterDiameters of the one nearest `anchor` (else of the
  // one with most neighbours).
  const double cluster2 = std::pow(kKnotClusterDiameters * diameter, 2);
  std::size_t best = 0, best_count = 0;
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    if (anchor) {
      if ((contacts[i] - *anchor).squaredNorm() < (contacts[best] - *anchor).squaredNorm()) best = i;
      continue;
    }
    std::size_t count = 0;
    for (const auto& q : contacts) count += (q - contacts[i]).squaredNorm() <= cluster2;
    if (count > best_count) best = i, best_count = count;
  }
  std::vector<Eigen::Vector3d> core;
  for (const auto& q : contacts)
    if ((q - contacts[best]).squaredNorm() <= cluster2) core.push_back(q);
  if (core.size() < 2) return points;
  if (found) *found = true;
  Eigen::Vector3d low = core.front(), high = core.front();
  for (const auto& p : core) low = low.cwiseMin(p), high = high.cwiseMax(p);
  const Eigen::Vector3d centre = (low + high) / 2;
  const double radius = (high - low).norm() / 2;
  if (radius < min_radius) {
    // Corners of a cube whose bounding sphere has min_radius: framing_camera frames a box.
    const Eigen::Vector3d half = Eigen::Vector3d::Constant(min_radius / std::sqrt(3.0));
    core.push_back(centre - half);
    core.push_back(centre + half);
  }
  return core;
}

Eigen::Matrix4f view_matrix(const CameraSpec& camera) {
  const Eigen::Vector3d forward = (camera.target - camera.eye).normalized();
  Eigen::Vector3d side = forward.cross(camera.up);
  if (side.squaredNorm() < 1e-20) side = forward.cross(Eigen::Vector3d::UnitY());  // up along the view axis
  side.normalize();
  const Eigen::Vector3d up = side.cross(forward);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<1, 3>(0, 0) = side.transpose();
  m.block<1, 3>(1, 0) = up.transpose();
  m.block<1, 3>(2, 0) = -forward.transpose();
  m(0, 3) = -side.dot(camera.eye);
  m(1, 3) = -up.dot(camera.eye);
  m(2, 3) = forward.dot(camera.eye);
  return m.cast<float>();
}

Eigen::Matrix4f projection_matrix(const CameraSpec& camera, double aspect) {
  const double f = 1 / std::tan(camera.fov_y_deg * kDegree / 2);
  const double n = camera.near_m, far = camera.far_m;
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m(0, 0) = f / aspect;
  m(1, 1) = f;
  m(2, 2) = (far + n) / (n - far);
  m(2, 3) = 2 * far * n / (n - far);
  m(3, 2) = -1;
  return m.cast<float>();
}

bool project_to_pixel(const CameraSpec& camera, int width, int height, const Eigen::Vector3d& p_world,
                      Eigen::Vector2d& pixel) {
  const Eigen::Matrix4d clip_from_world =
      (projection_matrix(camera, double(width) / height) * view_matrix(camera)).cast<double>();
  const Eigen::Vector4d clip = clip_from_world * p_world.homogeneous();
  if (clip.w() <= 0) return false;
  const double x_ndc = clip.x() / clip.w(), y_ndc = clip.y() / clip.w();
  pixel = Eigen::Vector2d((x_ndc + 1) / 2 * width, (1 - y_ndc) / 2 * height);
  return true;
}

}  // namespace lapknot::viewer
