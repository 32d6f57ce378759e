#include "lapknot/viewer/scope.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace lapknot::viewer {
namespace {

constexpr double kDegree = std::numbers::pi / 180;

// The unit vector across the shaft towards which the lens looks at lens_roll = 0: straight down
// as seen along the shaft (the heading when the shaft itself is vertical).
Eigen::Vector3d lens_down(const ScopePose& pose, const Eigen::Vector3d& shaft) {
  const Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
  Eigen::Vector3d across = down - down.dot(shaft) * shaft;
  if (across.squaredNorm() < 1e-12) across = Eigen::Vector3d(std::sin(pose.yaw), std::cos(pose.yaw), 0);
  return across.normalized();
}

}  // namespace

Eigen::Vector3d scope_shaft(const ScopePose& pose) {
  return {std::cos(pose.pitch) * std::sin(pose.yaw), std::cos(pose.pitch) * std::cos(pose.yaw), -std::sin(pose.pitch)};
}

Eigen::Vector3d scope_lens(const ScopePose& pose) { return pose.port + pose.depth * scope_shaft(pose); }

Eigen::Vector3d scope_view_direction(const ScopePose& pose) {
  const Eigen::Vector3d shaft = scope_shaft(pose), down = lens_down(pose, shaft);
  const Eigen::Vector3d across = std::cos(pose.lens_roll) * down + std::sin(pose.lens_roll) * shaft.cross(down);
  const double angle = pose.angle_deg * kDegree;
  return (std::cos(angle) * shaft + std::sin(angle) * across).normalized();
}

CameraSpec scope_camera(const ScopePose& pose) {
  CameraSpec camera;
  camera.eye = scope_lens(pose);
  camera.target = camera.eye + 0.1 * scope_view_direction(pose);
  camera.up = Eigen::Vector3d::UnitZ();  // the camera head is held with the horizon level
  camera.fov_y_deg = pose.fov_y_deg;
  camera.near_m = 0.002;
  camera.far_m = 1.0;
  return camera;
}

ScopePose aim_scope(const Eigen::Vector3d& port, const Eigen::Vector3d& target, double depth) {
  ScopePose pose;
  pose.port = port;
  pose.depth = depth;
  const Eigen::Vector3d to = target - port;
  pose.yaw = std::atan2(to.x(), to.y());
  const double h = std::hypot(to.x(), to.y()), v = -to.z(), angle = pose.angle_deg * kDegree;
  // In the vertical plane through port and target the view is pitch + angle below horizontal; find
  // the pitch whose lens sees the target straight ahead. miss(pitch) falls as the pitch grows.
  auto miss = [&](double pitch) {
    return std::atan2(v - depth * std::sin(pitch), h - depth * std::cos(pitch)) - (pitch + angle);
  };
  double low = -std::numbers::pi / 2 + 1e-6, high = std::numbers::pi / 2 - angle;
  if (miss(high) > 0) {
    pose.pitch = high;  // the target is too steep below: look straight down
    return pose;
  }
  for (int k = 0; k < 60; ++k) {
    const double mid = (low + high) / 2;
    (miss(mid) > 0 ? low : high) = mid;
  }
  pose.pitch = (low + high) / 2;
  return pose;
}

Eigen::Vector3d scope_target(const engine::Snapshot& snapshot) {
  if (snapshot.pad.present) return snapshot.pad.centre + Eigen::Vector3d(0, 0, snapshot.pad.size.z() / 2);
  if (snapshot.thread.empty()) return Eigen::Vector3d::Zero();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : snapshot.thread) sum += p;
  return sum / double(snapshot.thread.size());
}

Eigen::Vector3d scope_port(const engine::Snapshot& snapshot) {
  const auto& [left, right] = snapshot.instruments;
  if (!left.present || !right.present) return scope_target(snapshot) + kDefaultScopePortOffset;
  // "Behind" is away from the target, on the ports' side (the trainee's), horizontally; -y when
  // the ports stand right above the target.
  const Eigen::Vector3d middle = (left.pivot + right.pivot) / 2;
  Eigen::Vector3d away = middle - scope_target(snapshot);
  away.z() = 0;
  away = away.norm() > 0.01 ? away.normalized() : Eigen::Vector3d(-Eigen::Vector3d::UnitY());
  return middle + kScopePortBehind * away + Eigen::Vector3d(0, 0, kScopePortAbove);
}

ScopePose default_scope(const engine::Snapshot& snapshot) {
  return aim_scope(scope_port(snapshot), scope_target(snapshot));
}

void ScopeControls::update(const KeyStates& keys, const MouseState& mouse, double dt, bool mouse_drives_instrument) {
  const bool drag = mouse_drives_instrument ? mouse.middle : (mouse.left || mouse.middle);
  if (drag) {
    pose_.yaw += spec_.orbit_rad_per_px * mouse.dx_px;
    pose_.pitch = std::clamp(pose_.pitch + spec_.orbit_rad_per_px * mouse.dy_px, spec_.min_pitch_rad, spec_.max_pitch_rad);
  }
  if (!mouse_drives_instrument || mouse.middle)
    pose_.depth = std::clamp(pose_.depth + spec_.depth_m_per_step * mouse.scroll, kScopeMinDepth, kScopeMaxDepth);
  const double turn = (keys[Key::R] ? 1.0 : 0.0) - (keys[Key::F] ? 1.0 : 0.0);
  pose_.lens_roll = std::remainder(pose_.lens_roll + turn * spec_.lens_rate_rad_per_s * dt, 2 * std::numbers::pi);
}

}  // namespace lapknot::viewer
