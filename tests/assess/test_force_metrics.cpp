#include "lapknot/assess/force_metrics.hpp"
#include "lapknot/common/error.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lapknot::assess {
namespace {

// Triangle pulse: 0 at t = 1 s, peak P = 4 N at t = 2 s, back to 0 at t = 4 s, zero until t = 5 s,
// sampled every 1 ms so the corners are samples.
struct Pulse {
  std::vector<double> time, force;
};

Pulse triangle() {
  Pulse p;
  for (int i = 0; i <= 5000; ++i) {
    const double t = i * 0.001;
    double f = 0.0;
    if (t > 1.0 && t <= 2.0) f = 4.0 * (t - 1.0);
    if (t > 2.0 && t < 4.0) f = 4.0 * (4.0 - t) / 2.0;
    p.time.push_back(t);
    p.force.push_back(f);
  }
  return p;
}

// Piecewise-linear integration is exact here, so only floating-point rounding (1e-9 relative of
// sums over 5000 terms) separates the results from the closed forms.
TEST(ForceStats, TrianglePulseHasItsClosedForms) {
  const Pulse p = triangle();
  const ForceStats stats = force_stats(p.time, p.force, 1.0);
  EXPECT_NEAR(stats.peak, 4.0, 1e-9);
  EXPECT_NEAR(stats.impulse, 0.5 * 4.0 * 3.0, 1e-9);           // base 3 s, height 4 N
  EXPECT_NEAR(stats.time_above, 3.0 * (1.0 - 1.0 / 4.0), 1e-9);  // above 1 N for 3/4 of the base
  // integral F^2 = P^2 * base / 3 = 16 over 5 s of active time.
  EXPECT_NEAR(stats.rms, std::sqrt(16.0 / 5.0), 1e-9);
  EXPECT_NEAR(stats.active_time, 5.0, 1e-9);
}

TEST(ForceStats, ThresholdAtThePeakGivesNoTimeAbove) {
  const Pulse p = triangle();
  EXPECT_EQ(force_stats(p.time, p.force, 4.0).time_above, 0.0);
  EXPECT_NEAR(force_stats(p.time, p.force, 0.0).time_above, 3.0, 1e-9);
}

TEST(ForceStats, MaskLimitsTheStatisticsToActiveIntervals) {
  const Pulse p = triangle();
  std::vector<std::uint8_t> grasping(p.time.size(), 0);
  for (std::size_t i = 0; i < p.time.size(); ++i) grasping[i] = p.time[i] <= 2.0 + 1e-12;  // rising edge only
  const ForceStats stats = force_stats(p.time, p.force, 1.0, grasping);
  EXPECT_NEAR(stats.active_time, 2.0, 1e-9);
  EXPECT_NEAR(stats.impulse, 2.0, 1e-9);      // rising half: 1 s x 4 N / 2
  EXPECT_NEAR(stats.time_above, 0.75, 1e-9);  // from 1.25 s to 2 s
  EXPECT_NEAR(stats.rms, std::sqrt(16.0 / 3.0 / 2.0), 1e-9);
}

TEST(ForceStats, NothingActiveGivesZeros) {
  const Pulse p = triangle();
  const std::vector<std::uint8_t> never(p.time.size(), 0);
  const ForceStats stats = force_stats(p.time, p.force, 1.0, never);
  EXPECT_EQ(stats.peak, 0.0);
  EXPECT_EQ(stats.rms, 0.0);
  EXPECT_EQ(stats.active_time, 0.0);
}

TEST(ForceStats, MagnitudesAreEuclidean) {
  const std::vector<Vec3> forces = {{3.0, 4.0, 0.0}, {0.0, 0.0, -2.0}};
  const std::vector<double> m = magnitudes(forces);
  EXPECT_DOUBLE_EQ(m[0], 5.0);
  EXPECT_DOUBLE_EQ(m[1], 2.0);
}

TEST(ForceMetrics, ArraysOfDifferentLengthsAreABugError) {
  const std::vector<double> time{0.0, 0.001, 0.002}, force{1.0, 2.0};
  EXPECT_THROW(force_stats(time, force, 0.5), BugError);
  const std::vector<double> force3{1.0, 2.0, 3.0};
  const std::vector<std::uint8_t> mask{1, 1};
  EXPECT_THROW(force_stats(time, force3, 0.5, mask), BugError);
  const std::vector<std::uint8_t> full_mask{1, 1, 1};
  EXPECT_GT(force_stats(time, force3, 0.5, full_mask).peak, 0.0);
}

}  // namespace
}  // namespace lapknot::assess
