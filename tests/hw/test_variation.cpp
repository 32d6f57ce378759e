// Varied hands: the time map, the moved tip, the tremor's bounds, and the draws (deterministic,
// within their ranges, one person for both hands).
#include <lapknot/hw/scripted.hpp>
#include <lapknot/hw/variation.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "allocation_counter.hpp"

namespace lapknot::hw::variation_test {
namespace {

const std::string kCircleFile = std::string(LAPKNOT_SOURCE_DIR) + "/data/trajectories/circle.json";  // 0..2 s

VariedDevice varied_circle(const HandVariation& v) {
  return VariedDevice(std::make_unique<ScriptedDevice>(load_trajectory(kCircleFile)), v);
}

// A person's timing alone: no offset, no tremor.
HandVariation timing(double tempo, double delay, double pause_at = -1, double pause = 0) {
  HandVariation v;
  v.tempo = tempo;
  v.delay_s = delay;
  v.pause_at_s = pause_at;
  v.pause_s = pause;
  return v;
}

// The time map written piece by piece, apart from the implementation's one-line formula.
double expected_script_time(double t, double tempo, double delay, double pause_at, double pause) {
  if (t <= delay) return 0;
  const double moving = t - delay;             // seconds since the hand started
  const double pause_start = pause_at / tempo;  // ... when the script reaches pause_at
  if (moving <= pause_start) return tempo * moving;
  if (moving <= pause_start + pause) return pause_at;
  return pause_at + tempo * (moving - pause_start - pause);
}

TEST(HandVariation, TimeMapHasTheDelayThePauseAndTheTempo) {
  const HandVariation v = timing(1.2, 0.05, 1.0, 2.0);
  for (double t = 0; t < 6; t += 0.0037) {
    EXPECT_NEAR(v.script_time(t), expected_script_time(t, 1.2, 0.05, 1.0, 2.0), 1e-12) << "t = " << t;
  }
  EXPECT_EQ(v.script_time(0.03), 0.0);                      // not started
  EXPECT_NEAR(v.script_time(0.05 + 1.0 / 1.2 + 1.0), 1.0, 1e-12);  // in the pause
  EXPECT_NEAR(v.script_time(0.05 + 1.0 / 1.2 + 2.0 + 0.5), 1.6, 1e-12);  // after it, at tempo
  // No pause, slower: the map is a delayed line.
  EXPECT_NEAR(timing(0.9, 0.1).script_time(2.1), 1.8, 1e-12);
}

TEST(VariedDevice, ReadsTheInnerDeviceAtTheMappedTime) {
  const HandVariation v = timing(0.85, 0.07, 0.6, 2.0);
  VariedDevice device = varied_circle(v);
  const ScriptedTrajectory script = load_trajectory(kCircleFile);
  for (double t = 0; t < 5; t += 0.01) {
    DeviceSample sample;
    device.read(t, sample);
    const DeviceSample expected = script.evaluate(v.script_time(t));
    EXPECT_EQ(sample.timestamp_s, t);  // the session's clock, not the script's
    EXPECT_EQ(sample.direction_D, expected.direction_D) << t;
    EXPECT_EQ(sample.insertion_depth_m, expected.insertion_depth_m) << t;
    EXPECT_EQ(sample.roll_rad, expected.roll_rad) << t;
  }
}

TEST(VariedDevice, EndsOnlyWhenTheInnerDeviceHasEndedAtTheMappedTime) {
  VariedDevice device = varied_circle(timing(0.5, 0.1));  // the 2 s circle takes 4 s, from 0.1 s
  DeviceSample sample;
  EXPECT_EQ(device.read(2.5, sample), ReadStatus::ok);   // the plain script has ended by now
  EXPECT_EQ(device.read(4.05, sample), ReadStatus::ok);
  EXPECT_EQ(device.read(4.15, sample), ReadStatus::end_of_stream);
  EXPECT_EQ(device.kind(), "varied scripted");
}

TEST(VariedDevice, ZeroVariationReproducesTheInnerDeviceBitForBit) {
  VariedDevice device = varied_circle(HandVariation{});
  ScriptedDevice plain(load_trajectory(kCircleFile));
  for (double t = -0.1; t < 2.5; t += 0.001) {
    DeviceSample a, b;
    const ReadStatus sa = device.read(t, a), sb = plain.read(t, b);
    ASSERT_EQ(sa, sb) << t;
    ASSERT_EQ(a.timestamp_s, b.timestamp_s);
    ASSERT_EQ(a.direction_D, b.direction_D) << t;
    ASSERT_EQ(a.insertion_depth_m, b.insertion_depth_m) << t;
    ASSERT_EQ(a.roll_rad, b.roll_rad);
    ASSERT_EQ(a.jaw_opening, b.jaw_opening);
    ASSERT_EQ(a.buttons, b.buttons);
  }
}

TEST(VariedDevice, OffsetMovesTheTipByExactlyTheOffset) {
  HandVariation v;
  v.tip_offset_m = {0.6e-3, -0.5e-3, 0.4e-3};
  VariedDevice device = varied_circle(v);
  const ScriptedTrajectory script = load_trajectory(kCircleFile);
  for (double t = 0; t < 2; t += 0.01) {
    DeviceSample sample;
    device.read(t, sample);
    const DeviceSample inner = script.evaluate(t);
    // 1e-15 m: a few ulps of the 0.15 m tip, through the norm and the division.
    EXPECT_LT((tip_position_D(sample) - (tip_position_D(inner) + v.tip_offset_m)).norm(), 1e-15) << t;
    EXPECT_NEAR(sample.direction_D.norm(), 1.0, 1e-15);
    EXPECT_GT(sample.insertion_depth_m, 0.0);
    EXPECT_EQ(sample.roll_rad, inner.roll_rad);
    EXPECT_EQ(sample.jaw_opening, inner.jaw_opening);
    EXPECT_EQ(sample.buttons, inner.buttons);
  }
}

TEST(VariedDevice, ATipBehindThePivotStaysBehindIt) {
  // depth < 0: the tool pulled back past the pivot. The moved tip keeps that sign, so the
  // direction stays near the script's instead of turning round.
  const ScriptedTrajectory behind = parse_trajectory(R"({"keyframes": [
      {"t": 0, "trocar": {"pitch": 0.1, "yaw": 0.2, "depth": -0.02}}, {"t": 1, "trocar": {"pitch": 0.1, "yaw": 0.2, "depth": -0.02}}]})",
                                                     "behind.json");
  HandVariation v;
  v.tip_offset_m = {0.8e-3, 0.0, -0.3e-3};
  VariedDevice device(std::make_unique<ScriptedDevice>(behind), v);
  DeviceSample sample;
  device.read(0.5, sample);
  const DeviceSample inner = behind.evaluate(0.5);
  EXPECT_LT(sample.insertion_depth_m, 0.0);
  EXPECT_GT(sample.direction_D.dot(inner.direction_D), 0.99);
  EXPECT_LT((tip_position_D(sample) - (tip_position_D(inner) + v.tip_offset_m)).norm(), 1e-15);
}

// Sign changes of one axis of the tremor over [0, seconds) at 1 kHz.
int sign_changes(const HandVariation& v, int axis, double seconds) {
  int changes = 0;
  double before = v.tremor_D(0)[axis];
  for (int k = 1; k < static_cast<int>(seconds * 1000); ++k) {
    const double now = v.tremor_D(k * 1e-3)[axis];
    changes += (now > 0) != (before > 0);
    before = now;
  }
  return changes;
}

TEST(VariedDevice, TremorIsBoundedByItsAmplitudeAtItsFrequency) {
  VariationRanges ranges;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const HandVariation drawn = draw_variation(seed, ranges, 1);
    HandVariation v;  // the tremor alone
    v.tremor_m = drawn.tremor_m;
    v.tremor_hz = drawn.tremor_hz;
    v.tremor_phase = drawn.tremor_phase;
    VariedDevice device = varied_circle(v);
    const ScriptedTrajectory script = load_trajectory(kCircleFile);
    double largest = 0;
    Eigen::Vector3d largest_axis = Eigen::Vector3d::Zero();
    for (double t = 0; t < 2; t += 1e-3) {
      DeviceSample sample;
      device.read(t, sample);
      const Eigen::Vector3d moved = tip_position_D(sample) - tip_position_D(script.evaluate(t));
      largest = std::max(largest, moved.norm());
      largest_axis = largest_axis.cwiseMax(moved.cwiseAbs());
    }
    EXPECT_LE(largest, v.tremor_m + 1e-15) << "seed " << seed;
    // Every axis reaches its amplitude tremor_m / sqrt(3) (sampled at 1 kHz: within 1%).
    EXPECT_GT(largest_axis.minCoeff(), 0.99 * v.tremor_m / std::sqrt(3.0)) << "seed " << seed;
    // A sine of f Hz changes sign 2f times a second (+-1 at either end of the window).
    for (int axis = 0; axis < 3; ++axis) {
      EXPECT_NEAR(sign_changes(v, axis, 2.0), 4 * v.tremor_hz, 2.0) << "seed " << seed << " axis " << axis;
    }
  }
}

TEST(VariedDevice, ReadDoesNotAllocate) {
  HandVariation v = timing(1.1, 0.05, 1, 2);
  v.tip_offset_m = {1e-3, 0, 0};
  v.tremor_m = 0.3e-3;
  VariedDevice device = varied_circle(v);
  DeviceSample sample;
  device.read(0, sample);
  test::count_allocations(true);
  for (double t = 0; t < 4; t += 1e-3) device.read(t, sample);
  test::count_allocations(false);
  EXPECT_EQ(test::allocation_count(), 0);
}

TEST(DrawVariation, IsDeterministicAndPinnedToItsGenerator) {
  VariationRanges ranges;
  ranges.script_duration_s = 10;
  for (std::uint64_t seed : {0ull, 1ull, 2ull, 12345ull, ~0ull}) {
    for (int hand : {0, 1}) {
      const HandVariation a = draw_variation(seed, ranges, hand), b = draw_variation(seed, ranges, hand);
      EXPECT_EQ(a.tempo, b.tempo);
      EXPECT_EQ(a.delay_s, b.delay_s);
      EXPECT_EQ(a.pause_at_s, b.pause_at_s);
      EXPECT_EQ(a.tip_offset_m, b.tip_offset_m);
      EXPECT_EQ(a.tremor_phase, b.tremor_phase);
      EXPECT_EQ(a.describe(), b.describe());
    }
  }
  // Seed 1's stream starts at splitmix64's first output for 1 (0x910a2dec89025cc1), whose first
  // output is 0x5e41ab087439611e; its top 53 bits give the tempo. The same on every standard
  // library: the draws use no std:: distribution.
  const double u = static_cast<double>(0x5e41ab087439611eull >> 11) * 0x1.0p-53;
  EXPECT_EQ(draw_variation(1, ranges).tempo, 0.85 + (1.15 - 0.85) * u);
  EXPECT_NEAR(draw_variation(1, ranges).tempo, 0.9604568546955008, 1e-15);
}

TEST(DrawVariation, ConsecutiveSeedsAreUnrelatedPeople) {
  // Seeds 1, 2, 3 ... are how the tests and `lapknot vary` pick people. With the seed used as the
  // generator's state, seeds 1, 2, 5 and 9 all drew a delay of 0.075 s; here 40 consecutive seeds
  // fill ten bins of each range about evenly (4 expected per bin; 10 would be p < 0.01).
  std::array<int, 10> delay_bins{}, tempo_bins{};
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    const HandVariation v = draw_variation(seed, VariationRanges{});
    ++delay_bins[std::min(9, static_cast<int>(v.delay_s / 0.01))];
    ++tempo_bins[std::min(9, static_cast<int>((v.tempo - 0.85) / 0.03))];
  }
  EXPECT_LT(*std::max_element(delay_bins.begin(), delay_bins.end()), 10);
  EXPECT_LT(*std::max_element(tempo_bins.begin(), tempo_bins.end()), 10);
}

TEST(DrawVariation, StaysWithinItsRangesAndCoversThem) {
  VariationRanges ranges;
  ranges.script_duration_s = 14.55;
  const int seeds = 2000;
  int pauses = 0;
  double tempo_lo = 2, tempo_hi = 0, offset_hi = 0, delay_hi = 0, hz_lo = 100, hz_hi = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    for (int hand : {0, 1}) {
      const HandVariation v = draw_variation(static_cast<std::uint64_t>(seed), ranges, hand);
      ASSERT_GE(v.tempo, 0.85);
      ASSERT_LT(v.tempo, 1.15);
      ASSERT_GE(v.delay_s, 0.0);
      ASSERT_LT(v.delay_s, 0.1);
      ASSERT_LE(v.tip_offset_m.norm(), 1e-3);
      ASSERT_EQ(v.tremor_m, 0.3e-3);
      ASSERT_GE(v.tremor_hz, 8.0);
      ASSERT_LT(v.tremor_hz, 12.0);
      for (double phase : v.tremor_phase) {
        ASSERT_GE(phase, 0.0);
        ASSERT_LT(phase, 2 * M_PI);
      }
      if (v.pause_at_s >= 0) {
        ASSERT_EQ(v.pause_s, 2.0);
        ASSERT_GE(v.pause_at_s, 0.25 * 14.55);  // in the middle half of the script
        ASSERT_LT(v.pause_at_s, 0.75 * 14.55);
      } else {
        ASSERT_EQ(v.pause_s, 0.0);
      }
      if (hand == 0) pauses += v.pause_at_s >= 0;
      tempo_lo = std::min(tempo_lo, v.tempo);
      tempo_hi = std::max(tempo_hi, v.tempo);
      offset_hi = std::max(offset_hi, v.tip_offset_m.norm());
      delay_hi = std::max(delay_hi, v.delay_s);
      hz_lo = std::min(hz_lo, v.tremor_hz);
      hz_hi = std::max(hz_hi, v.tremor_hz);
    }
  }
  // About half the people pause (binomial, 2000 draws: sd 1.1%).
  EXPECT_NEAR(static_cast<double>(pauses) / seeds, 0.5, 0.05);
  EXPECT_LT(tempo_lo, 0.86);
  EXPECT_GT(tempo_hi, 1.14);
  EXPECT_GT(offset_hi, 0.99e-3);
  EXPECT_GT(delay_hi, 0.099);
  EXPECT_LT(hz_lo, 8.1);
  EXPECT_GT(hz_hi, 11.9);
  // No pause without a script to pause in.
  EXPECT_LT(draw_variation(3, VariationRanges{}).pause_at_s, 0.0);
}

TEST(DrawVariation, BothHandsAreOnePersonWithTheirOwnTips) {
  VariationRanges ranges;
  ranges.script_duration_s = 20;
  int pausing = 0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    const HandVariation left = draw_variation(seed, ranges, 0), right = draw_variation(seed, ranges, 1);
    EXPECT_EQ(left.tempo, right.tempo);
    EXPECT_EQ(left.delay_s, right.delay_s);
    EXPECT_EQ(left.pause_at_s, right.pause_at_s);
    EXPECT_EQ(left.pause_s, right.pause_s);
    EXPECT_EQ(left.tremor_hz, right.tremor_hz);
    EXPECT_NE(left.tip_offset_m, right.tip_offset_m);
    EXPECT_NE(left.tremor_phase, right.tremor_phase);
    pausing += left.pause_at_s >= 0;
    // Another person is another hand: the offset depends on the seed too.
    EXPECT_NE(left.tip_offset_m, draw_variation(seed + 1, ranges, 0).tip_offset_m);
  }
  EXPECT_GT(pausing, 0);
}

TEST(HandVariation, DescribesItself) {
  HandVariation v = timing(1.07, 0.04, 3.14, 2);
  v.tip_offset_m = {0.62e-3, 0, 0};
  v.tremor_m = 0.3e-3;
  v.tremor_hz = 9.43;
  EXPECT_EQ(v.describe(), "tempo 1.07, delay 0.04 s, pause 2.0 s at 3.1 s, offset 0.62 mm, tremor 0.30 mm at 9.4 Hz");
  EXPECT_EQ(HandVariation{}.describe(), "tempo 1.00, delay 0.00 s, offset 0.00 mm, tremor 0.00 mm at 10.0 Hz");
}

}  // namespace
}  // namespace lapknot::hw::variation_test
