// Instrument kinematics (Xitact: pivot, direction, depth, roll, jaw opening) and jaw geometry.
#include <gtest/gtest.h>

#include <cmath>

#include "lapknot/physics/instrument.hpp"

using namespace lapknot::physics;

TEST(Instrument, TipJawsAndReadout) {
  TrocarPose pose;
  pose.pivot = Vec3(0.1, 0, 0.1);
  pose.direction = Vec3(-1, 0, -1);  // normalised by set_pose
  pose.depth = 0.08;
  pose.roll = 0.3;
  pose.jaw_opening = 0.5;
  const Instrument tool({}, pose);
  const Vec3 d = Vec3(-1, 0, -1).normalized();
  EXPECT_NEAR((tool.tip() - (pose.pivot + 0.08 * d)).norm(), 0, 1e-15);
  // Each jaw makes half_angle with the shaft axis, in the plane of d and the opening axis.
  const double a = 0.5 * tool.geometry().max_half_angle;
  for (int side : {0, 1}) {
    const Segment j = tool.jaw(side);
    const Vec3 u = (j.b - j.a).normalized();
    EXPECT_NEAR(std::acos(u.dot(d)), a, 1e-12);
    EXPECT_NEAR(u.dot(tool.width_axis()), 0, 1e-12);
    EXPECT_NEAR((j.b - j.a).norm(), tool.geometry().jaw_length, 1e-15);
  }
  EXPECT_NEAR((tool.jaw(0).b - tool.jaw(1).b).norm(), 2 * tool.geometry().jaw_length * std::sin(a), 1e-12);
  const InstrumentReadout r = tool.readout();
  EXPECT_EQ(r.tip, tool.tip());
  EXPECT_NEAR((r.direction - d).norm(), 0, 1e-15);
  EXPECT_EQ(r.roll, 0.3);
  EXPECT_EQ(r.jaw_opening, 0.5);
  EXPECT_EQ(r.shaft_radius, 2.5e-3);
}

TEST(Instrument, TipPoseRoundTrip) {
  TrocarPose pose;
  pose.pivot = Vec3(0, 0, 0.1);
  pose.direction = Vec3(0.2, 0.1, -1);
  pose.depth = 0.09;
  pose.roll = -1.1;
  Instrument a({}, pose);
  Instrument b({}, TrocarPose{});
  b.set_tip_pose(a.tip(), a.tip_frame().linear(), 0.25);
  EXPECT_NEAR((b.tip() - a.tip()).norm(), 0, 1e-12);
  EXPECT_NEAR((b.tip_frame().linear() - a.tip_frame().linear()).norm(), 0, 1e-12);
  EXPECT_NEAR(b.pose().roll, -1.1, 1e-12);
  EXPECT_EQ(b.pose().jaw_opening, 0.25);
}

TEST(Instrument, BetweenJawsAndInnerGap) {
  TrocarPose pose;
  pose.pivot = Vec3(0, 0, 0.1);
  pose.direction = Vec3(0, 0, -1);
  pose.depth = 0.1;
  pose.jaw_opening = 1;
  const Instrument tool({}, pose);
  const Vec3 inside = tool.tip() + 0.007 * tool.direction();
  EXPECT_TRUE(tool.between_jaws(inside));
  EXPECT_FALSE(tool.between_jaws(tool.tip() - 0.001 * tool.direction()));      // behind the hinge
  EXPECT_FALSE(tool.between_jaws(inside + 0.003 * tool.width_axis()));         // beside the jaws
  const double a = tool.geometry().max_half_angle, R = tool.geometry().jaw_radius;
  EXPECT_NEAR(tool.inner_gap_at(inside), 2 * (0.007 * std::tan(a) - R / std::cos(a)), 1e-12);
  EXPECT_THROW(Instrument({}, TrocarPose{Vec3::Zero(), Vec3::Zero(), 0.1, 0, 0}), std::invalid_argument);
}
