// Event cues (hw/cues.hpp, issue 31): the detent at a grasp, the warning near the breaking load and
// the double tap of a square throw each appear within a tick of their event, stay within their amplitude, decay to zero, and are
// absent when disabled, at level 0 and on a fault.
#include "lapknot/hw/cues.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "lapknot/common/error.hpp"

namespace lapknot::hw {
namespace {

constexpr double kCueTick = 1e-3;
const Eigen::Vector3d kShaft_D(0, 0, -1);  // into the body: towards the hand is +z

TEST(EventCues, AGraspGivesOneHalfSineDetentTowardsTheHandThenNothing) {
  const CueGains gains;  // 0.5 N, 40 ms
  EventCues cues(gains, kCueTick);
  EXPECT_EQ(cues.update(false, 0, kShaft_D, 1, false).norm(), 0.0);
  double peak = 0, impulse = 0;
  int ticks_on = 0;
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d f = cues.update(k == 0, 0, kShaft_D, 1, false);
    if (k == 0) {
      EXPECT_GT(f.z(), 0.0) << "felt on the grasp's own tick";
    }
    EXPECT_NEAR(f.x(), 0, 1e-15);
    EXPECT_NEAR(f.y(), 0, 1e-15);
    EXPECT_GE(f.z(), 0.0) << "a detent pushes towards the hand only";
    peak = std::max(peak, f.norm());
    impulse += f.z() * kCueTick;
    ticks_on += f.norm() > 0 ? 1 : 0;
    if (k >= 40) {
      EXPECT_EQ(f.norm(), 0.0) << "tick " << k << ": the detent is over after 40 ms";
    }
  }
  EXPECT_EQ(ticks_on, 40);
  EXPECT_LE(peak, gains.detent_N);
  EXPECT_GT(peak, 0.99 * gains.detent_N);
  EXPECT_NEAR(impulse, gains.detent_N * 0.04 * 2 / std::numbers::pi, 1e-5) << "a half sine's area";
  EXPECT_EQ(cues.stats().detents, 1u);
}

TEST(EventCues, NearTheBreakingLoadABoundedVibrationStartsAtOnceAndFadesToZeroBelowTheRelease) {
  const CueGains gains;  // 0.3 N, 100 Hz, from 0.8, off below 0.75, 20 ms fade
  EventCues cues(gains, kCueTick);
  for (int k = 0; k < 50; ++k) ASSERT_EQ(cues.update(false, 0.79, kShaft_D, 1, false).norm(), 0.0) << "below the line";
  int sign_changes = 0;
  double previous = 0, peak = 0;
  for (int k = 0; k < 200; ++k) {  // 0.2 s over the line (0.77 after the crossing: inside the hysteresis)
    const double f = cues.update(false, k == 0 ? 0.81 : 0.77, kShaft_D, 1, false).z();
    if (k == 0) {
      EXPECT_NE(f, 0.0) << "felt on the crossing's own tick";
    }
    if (previous != 0 && f * previous < 0) ++sign_changes;
    previous = f;
    peak = std::max(peak, std::abs(f));
  }
  EXPECT_TRUE(cues.warning());
  EXPECT_NEAR(sign_changes, 2 * 100 * 0.2, 2) << "100 Hz";
  EXPECT_LE(peak, gains.vibration_N);
  EXPECT_GT(peak, 0.95 * gains.vibration_N);
  // Below the release: it fades over 20 ms, its amplitude never growing, then is zero for good.
  double envelope = gains.vibration_N;
  for (int k = 0; k < 100; ++k) {
    const double f = std::abs(cues.update(false, 0.7, kShaft_D, 1, false).z());
    EXPECT_LE(f, envelope + 1e-12) << k;
    if (k < 20) envelope = gains.vibration_N * (20.0 - k) / 20.0;
    if (k >= 20) {
      ASSERT_EQ(f, 0.0) << "tick " << k << " after the release";
    }
  }
  EXPECT_FALSE(cues.warning());
  EXPECT_EQ(cues.stats().warnings, 1u);
  EXPECT_EQ(cues.stats().warning_ticks, 220u);
}

TEST(EventCues, ASquareThrowIsADoubleTapTowardsTheHandFromTheNextTick) {
  const CueGains gains;  // 0.5 N, 60 ms: 20 ms tap, 20 ms gap, 20 ms tap
  EventCues cues(gains, kCueTick);
  EXPECT_EQ(cues.update(false, 0, kShaft_D, 1, false).norm(), 0.0);
  cues.square_throw_laid();
  double impulse = 0, peak = 0;
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d f = cues.update(false, 0, kShaft_D, 1, false);
    EXPECT_NEAR(f.x(), 0, 1e-15);
    EXPECT_NEAR(f.y(), 0, 1e-15);
    // The closed form: a half sine on ticks 0-19 and 40-59, sampled at each tick's middle.
    const int part = k / 20;
    const double expected = k < 60 && part != 1 ? gains.square_N * std::sin(std::numbers::pi * ((k % 20) + 0.5) / 20) : 0.0;
    ASSERT_NEAR(f.z(), expected, 1e-15) << "tick " << k;
    if (k < 60 && part != 1) {
      EXPECT_GT(f.z(), 0.0) << "felt on every tick of a tap, towards the hand";
    }
    impulse += f.z() * kCueTick;
    peak = std::max(peak, f.norm());
  }
  EXPECT_LE(peak, gains.square_N);
  EXPECT_GT(peak, 0.99 * gains.square_N);
  // Two half sines sampled at 20 tick middles each: sum sin(pi (i + 1/2) / 20) = 1 / sin(pi / 40).
  EXPECT_NEAR(impulse, 2 * gains.square_N * kCueTick / std::sin(std::numbers::pi / 40), 1e-15) << "two taps' area";
  EXPECT_EQ(cues.stats().squares, 1u);
  // At half a level, half the tap; a fault on the tap's first tick cancels it for good.
  EventCues half(gains, kCueTick), faulted(gains, kCueTick);
  half.square_throw_laid();
  EXPECT_NEAR(half.update(false, 0, kShaft_D, 0.5, false).z(), 0.5 * gains.square_N * std::sin(std::numbers::pi * 0.5 / 20), 1e-15);
  faulted.square_throw_laid();
  EXPECT_EQ(faulted.update(false, 0, kShaft_D, 1, true).norm(), 0.0);
  for (int k = 0; k < 80; ++k) EXPECT_EQ(faulted.update(false, 0, kShaft_D, 1, false).norm(), 0.0) << k;
  EXPECT_EQ(faulted.stats().squares, 0u);
  // Disabled cues ignore it.
  CueGains off;
  off.enabled = false;
  EventCues disabled(off, kCueTick);
  disabled.square_throw_laid();
  EXPECT_EQ(disabled.update(false, 0, kShaft_D, 1, false).norm(), 0.0);
}

TEST(EventCues, AbsentWhenDisabledAtLevelZeroAndOnAFault) {
  CueGains off;
  off.enabled = false;
  EventCues disabled(off, kCueTick), default_made, at_zero(CueGains{}, kCueTick), faulted(CueGains{}, kCueTick);
  for (int k = 0; k < 100; ++k) {
    const bool grasp = k % 30 == 0;
    EXPECT_EQ(disabled.update(grasp, 0.95, kShaft_D, 1, false).norm(), 0.0);
    EXPECT_EQ(default_made.update(grasp, 0.95, kShaft_D, 1, false).norm(), 0.0);
    EXPECT_EQ(at_zero.update(grasp, 0.95, kShaft_D, 0, false).norm(), 0.0);
  }
  // A fault zeroes both cues at once and cancels them: after it, nothing until a new event.
  EXPECT_GT(faulted.update(true, 0.95, kShaft_D, 1, false).norm(), 0.0);
  EXPECT_EQ(faulted.update(false, 0.95, kShaft_D, 1, true).norm(), 0.0);
  for (int k = 0; k < 50; ++k) EXPECT_EQ(faulted.update(false, 0.5, kShaft_D, 1, false).norm(), 0.0) << k;
  // Half a level, half the force.
  EventCues full(CueGains{}, kCueTick), half(CueGains{}, kCueTick);
  EXPECT_DOUBLE_EQ(half.update(true, 0, kShaft_D, 0.5, false).z(), 0.5 * full.update(true, 0, kShaft_D, 1, false).z());
}

TEST(EventCues, GainsOutsideTheirSafeRangesAreRefusedByName) {
  EXPECT_NO_THROW(validate_cue_gains(CueGains{}, kCueTick, "c.json"));
  const auto refused = [](CueGains gains, const std::string& field) {
    try {
      validate_cue_gains(gains, kCueTick, "c.json", "cues.");
      ADD_FAILURE() << field << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "cues." + field) << e.what();
    }
  };
  CueGains g;
  g.detent_N = 2;
  refused(g, "detent_N");
  g = {};
  g.vibration_Hz = 400;  // above a quarter of 1 kHz
  refused(g, "vibration_Hz");
  g = {};
  g.release_fraction = 0.9;  // above the warning line
  refused(g, "release_fraction");
  g = {};
  g.fade_s = std::nan("");
  refused(g, "fade_s");
  g = {};
  g.square_N = 1.5;
  refused(g, "square_N");
  g = {};
  g.square_s = 0.01;  // taps under 5 ms
  refused(g, "square_s");
}

}  // namespace
}  // namespace lapknot::hw
