// Guidance forces against closed forms: a hand 5 mm off the reference feels k * 5 mm, a hand moving
// off the reference's velocity feels c * dv, the cue scales with the level, is capped, is zero at
// once on a fault; the nearest-point mode guides a slow hand along the path instead of dragging it;
// gains outside the safe range are refused by name; the per-tick update never allocates.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/guidance.hpp>
#include <lapknot/hw/scripted.hpp>

#include "allocation_counter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

using namespace lapknot;
using Eigen::Vector3d;

namespace {

constexpr double kGuidanceDt = 1e-3;

// A straight reference along x at 0.1 m/s, 12 cm below the pivot: 2 s, 2001 samples.
std::shared_ptr<const hw::ReferencePath> straight_path() {
  std::vector<Vector3d> points;
  for (int j = 0; j <= 2000; ++j) points.emplace_back(0.1 * j * kGuidanceDt, 0, -0.12);
  return std::make_shared<const hw::ReferencePath>(hw::reference_from_points(std::move(points), kGuidanceDt));
}

hw::GuidanceGains gains(hw::GuidanceMode mode, double k, double c) {
  hw::GuidanceGains g;
  g.mode = mode;
  g.stiffness_N_per_m = k;
  g.damping_Ns_per_m = c;
  return g;
}

std::string error_of(const hw::GuidanceGains& g) {
  try {
    hw::validate_guidance_gains(g, "exercise.json", "guidance.");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Guidance, TimeIndexedSpringPullsAHandFiveMillimetresOffBackByKTimesTheOffset) {
  const auto path = straight_path();
  hw::GuidanceField field(path, gains(hw::GuidanceMode::time_indexed, 200, 2));
  const Vector3d offset(0, 0.005, 0);  // 5 mm beside the path, moving with it
  for (std::uint64_t tick = 0; tick < 1500; ++tick) {
    const Vector3d& f = field.update(tick, path->tip_D[tick] + offset, path->velocity_D[tick], false);
    // k * 0.005 = 1 N towards the path; the velocities match, so no damping.
    ASSERT_NEAR(f.x(), 0.0, 1e-12) << tick;
    ASSERT_NEAR(f.y(), -200 * 0.005, 1e-12) << tick;
    ASSERT_NEAR(f.z(), 0.0, 1e-12) << tick;
    ASSERT_NEAR(field.deviation_m(), 0.005, 1e-15);
  }
  EXPECT_EQ(field.stats().guided_ticks, 1500u);
  EXPECT_NEAR(field.stats().mean_force_N(), 1.0, 1e-12);
  EXPECT_NEAR(field.stats().mean_deviation_m(), 0.005, 1e-15);
  EXPECT_NEAR(field.stats().time_under_guidance_s(kGuidanceDt), 1.5, 1e-12);
}

TEST(Guidance, DampingIsTheGainTimesTheVelocityDifferenceAndTheLevelScalesTheCue) {
  const auto path = straight_path();
  for (const double level : {1.0, 0.5, 0.25}) {
    hw::GuidanceGains g = gains(hw::GuidanceMode::time_indexed, 200, 2);
    g.level = level;
    hw::GuidanceField field(path, g);
    // On the path, 0.1 m/s faster than the reference across it and 0.05 m/s behind along it.
    const Vector3d v = path->velocity_D[100] + Vector3d(-0.05, 0.1, 0);
    const Vector3d& f = field.update(100, path->tip_D[100] + Vector3d(0, 0.005, 0), v, false);
    EXPECT_NEAR(f.x(), level * 2 * 0.05, 1e-12);
    EXPECT_NEAR(f.y(), level * (-200 * 0.005 - 2 * 0.1), 1e-12);
  }
}

TEST(Guidance, NearestAheadGuidesASlowHandAlongThePathWithoutDraggingIt) {
  const auto path = straight_path();
  hw::GuidanceField nearest(path, gains(hw::GuidanceMode::nearest_ahead, 200, 2));
  hw::GuidanceField timed(path, gains(hw::GuidanceMode::time_indexed, 200, 2));
  // The hand goes at half the reference's speed, 5 mm beside it.
  const Vector3d offset(0, 0.005, 0);
  for (std::uint64_t tick = 0; tick <= 1000; tick += 2) {
    const Vector3d tip = path->tip_D[tick / 2] + offset;
    const Vector3d v = 0.5 * path->velocity_D[tick / 2];
    const Vector3d& f = nearest.update(tick, tip, v, false);
    // Across the path: k * 5 mm; along it nothing (the damper acts across only).
    ASSERT_NEAR(f.x(), 0.0, 1e-9) << tick;
    ASSERT_NEAR(f.y(), -1.0, 1e-12) << tick;
    ASSERT_EQ(nearest.cursor(), tick / 2);
    timed.update(tick, tip, v, false);
  }
  // The time-indexed spring pulls the same hand on in time: 50 mm behind at t = 1 s is 10 N asked,
  // the 3 N cap given, almost all of it along the path.
  EXPECT_NEAR(timed.force_D().norm(), 3.0, 1e-12);
  EXPECT_GT(timed.force_D().x(), 2.9);
}

TEST(Guidance, TheCursorNeverGoesBackAndLooksOnlyAsFarAheadAsAllowed) {
  const auto path = straight_path();
  hw::GuidanceGains g = gains(hw::GuidanceMode::nearest_ahead, 200, 0);
  g.look_ahead_s = 0.1;  // 100 samples, 10 mm of this path
  hw::GuidanceField field(path, g);
  field.update(0, path->tip_D[1000], Vector3d::Zero(), false);  // far ahead: one look-ahead at a time
  EXPECT_EQ(field.cursor(), 100u);
  field.update(1, path->tip_D[1000], Vector3d::Zero(), false);
  EXPECT_EQ(field.cursor(), 200u);
  field.update(2, path->tip_D[0], Vector3d::Zero(), false);  // back at the start: the cursor stays
  EXPECT_EQ(field.cursor(), 200u);
  EXPECT_NEAR(field.force_D().x(), 3.0, 1e-12);  // pulled forward to the cursor (20 mm: 4 N asked, 3 N cap)
}

TEST(Guidance, APauseLongerThanTheLookAheadIsLookedAcrossSoAHandOnThePathStaysOnIt) {
  // 0.5 s along x at 0.1 m/s, 1 s still (a hand waiting: four look-aheads), 0.5 s on along y.
  std::vector<Vector3d> points;
  for (int j = 0; j <= 500; ++j) points.emplace_back(0.1 * j * kGuidanceDt, 0, -0.12);
  for (int j = 1; j <= 1000; ++j) points.push_back(points.back());
  const Vector3d corner = points.back();
  for (int j = 1; j <= 500; ++j) points.push_back(corner + Vector3d(0, 0.1 * j * kGuidanceDt, 0));
  const auto path = std::make_shared<const hw::ReferencePath>(hw::reference_from_points(std::move(points), kGuidanceDt));
  hw::GuidanceGains g = gains(hw::GuidanceMode::nearest_ahead, 200, 2);
  g.look_ahead_s = 0.25;
  hw::GuidanceField field(path, g);
  // A hand on the path at its pace feels nothing and is never off it.
  for (std::size_t tick = 0; tick < path->tip_D.size(); ++tick) {
    const Vector3d& f = field.update(tick, path->tip_D[tick], path->velocity_D[tick], false);
    ASSERT_NEAR(f.norm(), 0.0, 1e-9) << tick;
    if (tick >= 501 && tick <= 1500) {
      ASSERT_EQ(field.cursor(), 500u) << "at rest on the still stretch: its first sample, tick " << tick;
    }
  }
  EXPECT_EQ(field.stats().deviation_max_m, 0.0);
  EXPECT_EQ(field.cursor(), path->tip_D.size() - 1);
  // Counting every sample, the search from the pause's start would reach only 250 still ones
  // ahead, and the hand leaving the pause would be pulled back to the corner, 10 mm after 0.1 s.
  hw::GuidanceField again(path, g);
  for (std::size_t tick = 0; tick <= 1500; ++tick) again.update(tick, path->tip_D[tick], path->velocity_D[tick], false);
  again.update(1600, path->tip_D[1600], path->velocity_D[1600], false);
  EXPECT_EQ(again.cursor(), 1600u);
  EXPECT_NEAR(again.force_D().norm(), 0.0, 1e-9);
}

TEST(Guidance, TheCueIsCappedAndZeroAtOnceOnAFault) {
  const auto path = straight_path();
  hw::GuidanceField field(path, gains(hw::GuidanceMode::time_indexed, 500, 0));
  const Vector3d& far = field.update(10, path->tip_D[10] + Vector3d(0, 0, 0.05), path->velocity_D[10], false);
  EXPECT_NEAR(far.norm(), 3.0, 1e-12);  // 25 N asked, max_force_N given
  EXPECT_NEAR(far.z(), -3.0, 1e-12);
  const Vector3d& faulted = field.update(11, path->tip_D[11] + Vector3d(0, 0, 0.05), path->velocity_D[11], true);
  EXPECT_EQ(faulted, Vector3d::Zero());
  EXPECT_EQ(field.stats().guided_ticks, 1u);
  EXPECT_EQ(field.stats().ticks, 2u);  // the deviation is still measured
  // Level 0 (the unguided stage): no cue, the deviation measured.
  hw::GuidanceGains g = gains(hw::GuidanceMode::time_indexed, 500, 0);
  g.level = 0;
  hw::GuidanceField unguided(path, g);
  EXPECT_EQ(unguided.update(0, path->tip_D[0] + Vector3d(0, 0.004, 0), Vector3d::Zero(), false), Vector3d::Zero());
  EXPECT_NEAR(unguided.stats().deviation_max_m, 0.004, 1e-15);
  EXPECT_EQ(unguided.stats().guided_ticks, 0u);
  // A non-finite hand (the guard replaces such samples, but the cue must not pass one on).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(field.update(12, Vector3d(nan, 0, 0), Vector3d::Zero(), false), Vector3d::Zero());
}

TEST(Guidance, PastTheEndOfATimeIndexedReferenceTheTargetHoldsStill) {
  const auto path = straight_path();
  hw::GuidanceField field(path, gains(hw::GuidanceMode::time_indexed, 200, 2));
  const Vector3d& f = field.update(5000, path->tip_D.back(), Vector3d(0.01, 0, 0), false);
  EXPECT_NEAR(f.x(), -2 * 0.01, 1e-12);  // only the damper, against the hand's own motion
}

TEST(Guidance, GainsOutsideTheSafeRangeAreRefusedByName) {
  hw::GuidanceGains ok;
  EXPECT_EQ(error_of(ok), "");
  hw::GuidanceGains g = ok;
  g.stiffness_N_per_m = 600;
  EXPECT_EQ(error_of(g), "exercise.json: guidance.stiffness_N_per_m: is 600; allowed: a number from 0 to 500 N/m");
  g = ok;
  g.damping_Ns_per_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error_of(g).find("guidance.damping_Ns_per_m: is nan; allowed: a number from 0 to 5 N s/m"), std::string::npos);
  g = ok;
  g.max_force_N = 31;
  EXPECT_NE(error_of(g).find("guidance.max_force_N: is 31; allowed: a number from 0 to 5 N"), std::string::npos);
  g = ok;
  g.level = 1.5;
  EXPECT_NE(error_of(g).find("guidance.level: is 1.5; allowed: a number from 0 to 1"), std::string::npos);
  g = ok;
  g.look_ahead_s = 0;
  EXPECT_NE(error_of(g).find("guidance.look_ahead_s"), std::string::npos);
}

TEST(Guidance, AReferenceFromAScriptedDeviceHasOneSamplePerTickToTheEnd) {
  const char* script = R"({"keyframes": [
    {"t": 0.0, "trocar": {"direction": [0, 0, -1], "depth": 0.10}},
    {"t": 0.5, "trocar": {"direction": [0.2, 0, -1], "depth": 0.12}}]})";
  hw::ScriptedDevice device(hw::parse_trajectory(script, "script"));
  device.open();
  const hw::ReferencePath path = hw::reference_from_device(device, kGuidanceDt, 10.0, "scripted:script");
  ASSERT_GE(path.tip_D.size(), 501u);
  ASSERT_LE(path.tip_D.size(), 502u);
  const hw::ScriptedTrajectory trajectory = hw::parse_trajectory(script, "script");
  for (std::size_t k = 0; k <= 500; k += 50) {
    EXPECT_EQ(path.tip_D[k], hw::tip_position_D(trajectory.evaluate(static_cast<double>(k) * kGuidanceDt))) << k;
  }
  EXPECT_TRUE(path.velocity_D.front().allFinite());
  EXPECT_TRUE(path.velocity_D[250].allFinite());
}

TEST(Guidance, TheUpdateNeverAllocates) {
  const auto path = straight_path();
  hw::GuidanceField nearest(path, gains(hw::GuidanceMode::nearest_ahead, 200, 2));
  hw::GuidanceField timed(path, gains(hw::GuidanceMode::time_indexed, 200, 2));
  hw::test::count_allocations(true);
  for (std::uint64_t tick = 0; tick < 2000; ++tick) {
    nearest.update(tick, path->tip_D[tick] + Vector3d(0, 0.001, 0), Vector3d::Zero(), tick % 97 == 0);
    timed.update(tick, path->tip_D[tick] + Vector3d(0, 0.001, 0), Vector3d::Zero(), false);
  }
  hw::test::count_allocations(false);
  EXPECT_EQ(hw::test::allocation_count(), 0);
}
