// Needle geometry (chord, centroid, inertia against the closed form of a circular arc) and the
// free needle's rotation about its swage.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "lapknot/physics/needle.hpp"

using namespace lapknot::physics;

TEST(Needle, ShapeMatchesTheArc) {
  for (double fraction : {0.375, 0.5}) {
    NeedleDefinition d;
    d.circle_fraction = fraction;
    const NeedleShape shape = make_needle_shape(d, 257);
    const double alpha = 2 * std::numbers::pi * fraction;
    EXPECT_NEAR((shape.tip() - shape.swage()).norm(), d.chord, 1e-15);
    EXPECT_NEAR(shape.radius, d.chord / (2 * std::sin(alpha / 2)), 1e-15);
    // About the circle's centre every point is at rho: I_zz(centre) = m rho^2; the centroid is at
    // rho sin(alpha/2) / (alpha/2) from the centre, so I_zz(centroid) = m rho^2 - m c^2 (plus the
    // wire's own m d^2 / 8). Trapezoid sums over 257 samples: 1e-4 relative.
    const double c = shape.radius * std::sin(alpha / 2) / (alpha / 2);
    const double expected = d.mass * (shape.radius * shape.radius - c * c) + d.mass * d.wire_diameter * d.wire_diameter / 8;
    EXPECT_NEAR(shape.inertia(2, 2), expected, 1e-4 * expected);
  }
  NeedleDefinition bad;
  bad.circle_fraction = 0.6;
  EXPECT_THROW(make_needle_shape(bad), std::invalid_argument);
}

TEST(Needle, SwingsAboutItsSwageLikeAPendulum) {
  // Swage fixed (apparent gravity g), no loads, no damping: small swings about the swage have
  // omega^2 = m g l / I_s with l the swage-centroid distance; compare the quarter period.
  NeedleDefinition d;
  const NeedleShape shape = make_needle_shape(d);
  NeedleState s;
  // Arc in the vertical x-z plane, hanging: centroid straight below the swage, then tilted 0.05 rad.
  const Vec3 down = -shape.swage();  // swage to centroid in the body frame
  Eigen::Matrix3d hang = Eigen::Quaterniond::FromTwoVectors(down, -Vec3::UnitZ()).toRotationMatrix();
  s.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Vec3::UnitY()).toRotationMatrix() * hang);
  const double l = down.norm();
  const Eigen::Matrix3d r = s.orientation.toRotationMatrix();
  const Vec3 axis = Vec3::UnitY();
  const double i_s = axis.dot(r * shape.inertia * r.transpose() * axis) + d.mass * l * l;
  const double omega = std::sqrt(d.mass * 9.81 * l / i_s);
  const double h = 1e-5;
  double t = 0;
  auto swing = [&] {
    const Vec3 c = s.position - (s.position + s.orientation * shape.swage());
    return std::atan2(c.x(), -c.z());
  };
  const double start = swing();
  ASSERT_NEAR(std::abs(start), 0.05, 1e-9);
  const Vec3 swage0 = s.position + r * shape.swage();
  for (int k = 0; k < 100000; ++k) {
    rotate_needle(s, shape, d.mass, 0, Vec3(0, 0, -9.81), {}, h);
    t += h;
    if (swing() * start <= 0) break;  // first crossing of the vertical: a quarter period
  }
  // Backward Euler lengthens the period by O((omega h)^2) and the swing is small: 1%.
  EXPECT_NEAR(t, 0.5 * std::numbers::pi / omega, 0.01 * 0.5 * std::numbers::pi / omega);
  EXPECT_NEAR(((s.position + s.orientation * shape.swage()) - swage0).norm(), 0, 1e-12);
}
