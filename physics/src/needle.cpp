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

void step_needle(NeedleState& s, const NeedleShape& shape, double mass, double damping_rate, const Vec3& gravity,
                 const std::vector<PointLoad>& loads, double h) {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  const Eigen::Matrix3d rotation = s.orientation.toRotationMatrix();
  const Eigen::Matrix3d inertia = rotation * shape.inertia * rotation.transpose();
  Mat6 a = Mat6::Zero();
  a.topLeftCorner<3, 3>() = mass * (1 + h * damping_rate) * Eigen::Matrix3d::Identity();
  a.bottomRightCorner<3, 3>() = (1 + h * damping_rate) * inertia;
  Vec6 u;
  u << s.velocity, s.angular_velocity;
  Vec6 force;
  force << mass * gravity - damping_rate * mass * s.velocity, -damping_rate * (inertia * s.angular_velocity);
  for (const PointLoad& load : loads) {
    Eigen::Matrix<double, 3, 6> j;
    j << Eigen::Matrix3d::Identity(), -skew(load.point - s.position);
    const Vec3 point_velocity = j * u;
    force += j.transpose() * (load.force - load.damping * point_velocity);
    a += j.transpose() * (h * load.damping + h * h * load.stiffness) * j;
    force -= h * (j.transpose() * (load.stiffness * point_velocity));
  }
  const Vec6 du = a.ldlt().solve(h * force);
  u += du;
  s.velocity = u.head<3>();
  s.angular_velocity = u.tail<3>();
  s.position += h * s.velocity;
  const double turn = h * s.angular_velocity.norm();
  if (turn > 0) {
    s.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(turn, s.angular_velocity.normalized())) * s.orientation;
    s.orientation.normalize();
  }
}

}  // namespace lapknot::physics
