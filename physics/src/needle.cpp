#include "lapknot/physics/needle.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lapknot::physics {

namespace {
Eigen::Matrix3d skew(const Vec3& r) {
  Eigen::Matrix3d s;
  s << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
  return s;
}
}  // namespace

NeedleShape make_needle_shape(const NeedleDefinition& d, int samples) {
  if (d.circle_fraction != 0.375 && d.circle_fraction != 0.5) throw std::invalid_argument("needle circle_fraction must be 0.375 or 0.5");
  if (!(d.chord > 0) || !(d.wire_diameter > 0) || !(d.mass > 0)) throw std::invalid_argument("needle sizes and mass must be positive");
  if (samples < 3) throw std::invalid_argument("needle needs at least 3 samples");
  NeedleShape shape;
  shape.arc_angle = 2 * std::numbers::pi * d.circle_fraction;
  shape.radius = d.chord / (2 * std::sin(shape.arc_angle / 2));
  Vec3 centroid = Vec3::Zero();
  for (int k = 0; k < samples; ++k) {
    const double angle = -shape.arc_angle / 2 + shape.arc_angle * k / (samples - 1);
    shape.samples.push_back(shape.radius * Vec3(std::cos(angle), std::sin(angle), 0));
  }
  // Mass spread evenly along the arc (trapezoid weights), centroid and inertia from the samples.
  std::vector<double> weight(samples, 1.0 / (samples - 1));
  weight.front() = weight.back() = 0.5 / (samples - 1);
  for (int k = 0; k < samples; ++k) centroid += weight[k] * shape.samples[k];
  for (Vec3& p : shape.samples) p -= centroid;
  for (int k = 0; k < samples; ++k) {
    const Vec3& p = shape.samples[k];
    shape.inertia += d.mass * weight[k] * (p.squaredNorm() * Eigen::Matrix3d::Identity() - p * p.transpose());
  }
  // The wire's own cross-section (a thin rod's axial inertia) keeps the matrix well conditioned.
  shape.inertia += Eigen::Matrix3d::Identity() * (d.mass * d.wire_diameter * d.wire_diameter / 8);
  return shape;
}

void rotate_needle(NeedleState& s, const NeedleShape& shape, double mass, double damping_rate,
                   const Vec3& apparent_gravity, const std::vector<PointLoad>& loads, double h) {
  const Eigen::Matrix3d rotation = s.orientation.toRotationMatrix();
  const Vec3 swage = s.position + rotation * shape.swage();
  const Vec3 to_centre = s.position - swage;
  const Eigen::Matrix3d inertia = rotation * shape.inertia * rotation.transpose() +
                                  mass * (to_centre.squaredNorm() * Eigen::Matrix3d::Identity() - to_centre * to_centre.transpose());
  Eigen::Matrix3d a = (1 + h * damping_rate) * inertia;
  Vec3 torque = to_centre.cross(mass * apparent_gravity) - damping_rate * (inertia * s.angular_velocity);
  for (const PointLoad& load : loads) {
    const Eigen::Matrix3d j = -skew(load.point - swage);  // point velocity = j * omega
    const Vec3 point_velocity = j * s.angular_velocity;
    torque += j.transpose() * (load.force - load.damping * point_velocity - h * (load.stiffness * point_velocity));
    a += j.transpose() * (h * load.damping + h * h * load.stiffness) * j;
  }
  s.angular_velocity += a.ldlt().solve(h * torque);
  const double turn = h * s.angular_velocity.norm();
  if (turn > 0) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(turn, s.angular_velocity.normalized()));
    s.orientation = (q * s.orientation).normalized();
    s.position = swage + q * to_centre;
  }
}

}  // namespace lapknot::physics
