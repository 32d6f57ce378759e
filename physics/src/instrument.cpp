#include "lapknot/physics/instrument.hpp"

#include <cmath>
#include <stdexcept>

namespace lapknot::physics {

Vec3 roll_reference(const Vec3& direction) {
  Vec3 e1 = Vec3::UnitZ().cross(direction);
  if (e1.norm() < 1e-6) e1 = Vec3::UnitX().cross(direction);
  return e1.normalized();
}

Instrument::Instrument(InstrumentGeometry geometry, TrocarPose pose) : geometry_(geometry) { set_pose(pose); }

void Instrument::set_pose(const TrocarPose& pose) {
  if (!(pose.direction.norm() > 0)) throw std::invalid_argument("instrument direction must not be the zero vector");
  if (!(pose.jaw_opening >= 0 && pose.jaw_opening <= 1)) throw std::invalid_argument("jaw_opening must be in [0, 1]");
  pose_ = pose;
  pose_.direction.normalize();
  reference_ = roll_reference(pose_.direction);
}

void Instrument::set_tip_pose(const Vec3& tip, const Eigen::Matrix3d& rotation, double jaw_opening) {
  TrocarPose p = pose_;
  p.direction = rotation.col(2).normalized();
  p.depth = (tip - p.pivot).dot(p.direction);
  p.pivot = tip - p.depth * p.direction;  // the pivot moves onto the new axis
  const Vec3 e1 = roll_reference(p.direction), e2 = p.direction.cross(e1);
  p.roll = std::atan2(rotation.col(0).dot(e2), rotation.col(0).dot(e1));
  p.jaw_opening = jaw_opening;
  set_pose(p);
}

Vec3 Instrument::opening_axis() const {
  const Vec3 e2 = pose_.direction.cross(reference_);
  return std::cos(pose_.roll) * reference_ + std::sin(pose_.roll) * e2;
}

Vec3 Instrument::width_axis() const { return pose_.direction.cross(opening_axis()); }

Eigen::Isometry3d Instrument::tip_frame() const {
  Eigen::Isometry3d frame = Eigen::Isometry3d::Identity();
  frame.linear().col(0) = opening_axis();
  frame.linear().col(1) = width_axis();
  frame.linear().col(2) = pose_.direction;
  frame.translation() = tip();
  return frame;
}

Segment Instrument::shaft() const {
  const Vec3 t = tip();
  return {t - geometry_.shaft_length * pose_.direction, t};
}

Segment Instrument::jaw(int side) const {
  const double a = half_angle();
  const double sign = side == 0 ? 1.0 : -1.0;
  const Vec3 j = std::cos(a) * pose_.direction + sign * std::sin(a) * opening_axis();
  const Vec3 t = tip();
  return {t, t + geometry_.jaw_length * j};
}

bool Instrument::between_jaws(const Vec3& p) const {
  const Vec3 r = p - tip();
  const double s = r.dot(pose_.direction);
  if (s < 0 || s > geometry_.jaw_length) return false;
  if (std::abs(r.dot(width_axis())) > 0.5 * geometry_.jaw_width) return false;
  return std::abs(r.dot(opening_axis())) <= s * std::tan(half_angle()) + geometry_.jaw_radius;
}

double Instrument::inner_gap_at(const Vec3& p) const {
  const double s = std::max(0.0, (p - tip()).dot(pose_.direction));
  // Inner faces: each jaw's axis offset by its radius towards the other jaw.
  return std::max(0.0, 2 * (s * std::tan(half_angle()) - geometry_.jaw_radius / std::cos(half_angle())));
}

InstrumentReadout Instrument::readout() const {
  return {pose_.pivot, tip(), pose_.direction, pose_.roll, pose_.jaw_opening, geometry_.shaft_radius,
          geometry_.jaw_length};
}

}  // namespace lapknot::physics
