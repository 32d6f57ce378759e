#include "lapknot/assess/motion_metrics.hpp"
#include "lapknot/assess/smoothness.hpp"
#include "lapknot/common/error.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace lapknot::assess {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<double> uniform_time(int n, double dt) {
  std::vector<double> t(n);
  for (int i = 0; i < n; ++i) t[i] = i * dt;
  return t;
}

TEST(PathLength, CircleSampledAtNPointsIsItsInscribedPolygon) {
  // N chords of a circle of radius r: perimeter 2 N r sin(pi / N), tending to 2 pi r.
  const double r = 0.03;
  const int n = 360;
  std::vector<Vec3> p;
  for (int i = 0; i <= n; ++i) p.push_back({r * std::cos(2 * kPi * i / n), r * std::sin(2 * kPi * i / n), 0.1});
  EXPECT_NEAR(path_length(p), 2.0 * n * r * std::sin(kPi / n), 1e-12);
  EXPECT_NEAR(path_length(p), 2.0 * kPi * r, 2.0 * kPi * r * 1e-4);  // polygon error ~ pi^2/(6 N^2)
}

TEST(PathLength, FewerThanTwoSamplesHaveNoPath) {
  EXPECT_EQ(path_length(std::vector<Vec3>{}), 0.0);
  EXPECT_EQ(path_length(std::vector<Vec3>{{1.0, 2.0, 3.0}}), 0.0);
}

TEST(RollPath, WrappedRollCountsEveryTurnOnce) {
  // Three full turns at 0.1 rad per sample, stored wrapped into [-pi, pi).
  std::vector<double> roll;
  const int steps = static_cast<int>(std::round(6 * kPi / 0.1));
  for (int i = 0; i <= steps; ++i) roll.push_back(std::remainder(0.1 * i, 2 * kPi));
  EXPECT_NEAR(roll_path(roll), 0.1 * steps, 1e-9);
  // Back and forth counts both ways.
  EXPECT_NEAR(roll_path(std::vector<double>{0.0, 0.5, -0.5}), 1.5, 1e-15);
}

TEST(DirectionPath, SweepInAPlaneSumsItsAngle) {
  // Trocar direction swept by 90 degrees in 100 steps, then back by 30 degrees.
  std::vector<Vec3> d;
  for (int i = 0; i <= 100; ++i) d.push_back({std::cos(kPi / 2 * i / 100), 0.0, std::sin(kPi / 2 * i / 100)});
  for (int i = 1; i <= 30; ++i) {
    const double a = kPi / 2 - kPi / 180 * i;
    d.push_back({std::cos(a), 0.0, std::sin(a)});
  }
  EXPECT_NEAR(direction_path(d), kPi / 2 + kPi / 6, 1e-12);
}

TEST(DepthTravel, InAndOutCountsBoth) {
  EXPECT_NEAR(depth_travel(std::vector<double>{0.10, 0.12, 0.15, 0.11}), 0.09, 1e-15);
}

TEST(TipSpeed, ConstantVelocityGivesConstantSpeed) {
  const std::vector<double> t = uniform_time(50, 0.001);
  std::vector<Vec3> p;
  for (double ti : t) p.push_back({0.03 * ti, -0.04 * ti, 0.0});  // 50 mm/s
  for (double v : tip_speed(t, p)) EXPECT_NEAR(v, 0.05, 1e-9);
}

TEST(IdleTime, StillToolIsIdleThroughout) {
  const std::vector<double> t = uniform_time(1001, 0.001);
  const std::vector<Vec3> p(t.size(), Vec3{0.01, 0.02, 0.03});
  EXPECT_NEAR(idle_time(tip_speed(t, p), t, 0.005), 1.0, 1e-12);
  EXPECT_TRUE(speed_peaks(tip_speed(t, p), t, 0.0, 0.1, 0.01).empty());
}

TEST(IdleTime, OnlyIntervalsWithBothEndsBelowCount) {
  const std::vector<double> t = {0.0, 1.0, 2.0, 3.0, 4.0};
  const std::vector<double> v = {0.0, 0.0, 1.0, 0.0, 0.0};
  EXPECT_DOUBLE_EQ(idle_time(v, t, 0.5), 2.0);
}

// n bell-shaped movements of 0.5 s, one every second: a classic "reach" speed profile.
std::vector<double> bells(const std::vector<double>& t, int n, double spacing) {
  std::vector<double> v(t.size(), 0.0);
  for (std::size_t i = 0; i < t.size(); ++i)
    for (int k = 0; k < n; ++k) {
      const double c = 0.5 + k * spacing;
      v[i] += 0.1 * std::exp(-std::pow((t[i] - c) / 0.08, 2));
    }
  return v;
}

TEST(SpeedPeaks, CountsEachBellOnce) {
  const std::vector<double> t = uniform_time(5001, 0.001);
  EXPECT_EQ(speed_peaks(bells(t, 4, 1.0), t, 0.02, 0.25, 0.01).size(), 4u);
  EXPECT_TRUE(speed_peaks(bells(t, 4, 1.0), t, 0.1001, 0.25, 0.01).empty());  // peaks are 0.1 m/s
  EXPECT_TRUE(speed_peaks(bells(t, 4, 1.0), t, 0.02, 0.25, 0.1001).empty());  // none rises that far
}

TEST(SpeedPeaks, MinimumSeparationMergesCloseBumps) {
  // Two bells 0.2 s apart form two local maxima; a 0.25 s separation keeps only the higher one.
  const std::vector<double> t = uniform_time(2001, 0.001);
  const std::vector<double> v = bells(t, 2, 0.2);
  EXPECT_EQ(speed_peaks(v, t, 0.02, 0.0, 0.01).size(), 2u);
  EXPECT_EQ(speed_peaks(v, t, 0.02, 0.25, 0.01).size(), 1u);
  // The valley between them is at 2 * 0.1 * exp(-(0.1 / 0.08)^2) = 0.042 m/s, about 0.058 below
  // the peaks: a larger prominence also merges them.
  EXPECT_EQ(speed_peaks(v, t, 0.02, 0.0, 0.07).size(), 1u);
}

TEST(SpeedPeaks, NoisyPlateauIsOneMovement) {
  // Rest, a 1 s plateau at 50 mm/s with alternating +-1% ripple (hundreds of local maxima), rest.
  const std::vector<double> t = uniform_time(2001, 0.001);
  std::vector<double> v(t.size(), 0.0);
  for (std::size_t i = 500; i < 1500; ++i) v[i] = 0.05 * (1.0 + 0.01 * ((i % 2) ? 1 : -1));
  EXPECT_EQ(speed_peaks(v, t, 0.02, 0.0, 0.01).size(), 1u);
  // Without hysteresis every ripple crest is a peak; the separation then keeps them 0.25 s apart.
  const auto ripples = speed_peaks(v, t, 0.02, 0.25, 0.0);
  EXPECT_GE(ripples.size(), 4u);
  for (std::size_t k = 1; k < ripples.size(); ++k) EXPECT_GE(t[ripples[k]] - t[ripples[k - 1]], 0.25);
}

TEST(SpeedPeaks, MovementCutByTheWindowStillCounts) {
  // Speed already high at the first sample and still high at the last: the tool is taken as at
  // rest outside the span, so this is one movement.
  const std::vector<double> t = uniform_time(100, 0.001);
  const std::vector<double> v(t.size(), 0.06);
  EXPECT_EQ(speed_peaks(v, t, 0.02, 0.25, 0.01).size(), 1u);
}

TEST(MovementSegments, SplitAtTheSlowestSampleBetweenPeaks) {
  const std::vector<double> v = {0.0, 1.0, 3.0, 1.0, 0.5, 2.0, 4.0, 0.2, 0.1, 0.3};
  const std::vector<std::size_t> peaks = {2, 6};
  const auto segments = movement_segments(v, peaks);
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_EQ(segments[0].first, 0u);
  EXPECT_EQ(segments[0].last, 4u);   // 0.5 is the valley between the peaks
  EXPECT_EQ(segments[1].first, 4u);
  EXPECT_EQ(segments[1].last, 8u);   // 0.1 after the last peak
  EXPECT_TRUE(movement_segments(v, {}).empty());
}

TEST(MovingAverage, PreservesLinearSignalsAwayFromTheEnds) {
  const std::vector<double> t = uniform_time(101, 0.001);
  std::vector<double> x(t.size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 2.0 * i + 1.0;
  const std::vector<double> smooth = moving_average(x, t, 0.011);  // 11-sample window
  for (std::size_t i = 5; i + 5 < x.size(); ++i) EXPECT_NEAR(smooth[i], x[i], 1e-9);
  EXPECT_NEAR(smooth[0], (1.0 + 3 + 5 + 7 + 9 + 11) / 6.0, 1e-12);  // shrunk window at the start
  EXPECT_EQ(moving_average(x, t, 0.0), x);
}

TEST(MeanSampleRate, IsSamplesOverSpan) {
  EXPECT_NEAR(mean_sample_rate(uniform_time(1001, 0.001)), 1000.0, 1e-9);
  EXPECT_EQ(mean_sample_rate(std::vector<double>{1.0}), 0.0);
}

// Issue 22: a 1 s minimum-jerk reach of 186 mm with 2 s of rest on either side. The movement's
// segment runs from rest to rest; cut to the reach (out past the idle speed to its feet), its LDLJ
// is the reach's own, -5.32, while with the rest counted it is far off (the issue saw -7.41). Then
// the same with 0.05 mm of position noise, filtered as compute_metrics does: the feet are found in
// the noise, and the value stays within 5%.
TEST(WithoutRest, PerMovementSmoothnessIsTheMovementsOwn) {
  const double rate = 1000;
  const int n = 5001;
  const auto t = uniform_time(n, 1.0 / rate);
  std::vector<double> speed(n, 0.0), reach;
  for (int i = 0; i < n; ++i) {
    const double tau = t[i] - 2.0;
    if (tau < 0 || tau > 1) continue;
    speed[i] = 0.186 * (30 * tau * tau - 60 * std::pow(tau, 3) + 30 * std::pow(tau, 4));  // d/dt of min jerk
    reach.push_back(speed[i]);
  }
  const auto peaks = speed_peaks(speed, t, 0.02, 0.25, 0.01);
  ASSERT_EQ(peaks.size(), 1u);
  const auto segments = movement_segments(speed, peaks);
  ASSERT_EQ(segments.size(), 1u);
  EXPECT_EQ(segments[0].first, 0u);  // the rest is in the movement's segment
  const auto moving = without_rest(segments, speed, 0.005);
  ASSERT_EQ(moving.size(), 1u);
  const auto piece = [&](const SampleRange& r) { return std::span<const double>(speed).subspan(r.first, r.last - r.first + 1); };
  const double own = log_dimensionless_jerk(reach, rate);
  EXPECT_NEAR(log_dimensionless_jerk(piece(moving[0]), rate), own, 0.01 * std::abs(own));
  EXPECT_LT(log_dimensionless_jerk(piece(segments[0]), rate), own - 1.0);
  EXPECT_GE(moving[0].first, 1999u);
  EXPECT_LE(moving[0].last, 3001u);

  std::vector<Vec3> noisy(n);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 5e-5);
  for (int i = 0; i < n; ++i) {
    const double tau = std::clamp(t[i] - 2.0, 0.0, 1.0);
    noisy[i] = {0.186 * (10 * std::pow(tau, 3) - 15 * std::pow(tau, 4) + 6 * std::pow(tau, 5)) + noise(rng), noise(rng), noise(rng)};
  }
  const auto filtered = lowpass_zero_phase(std::span<const Vec3>(noisy), t, 6.0);
  const auto v = moving_average(tip_speed(t, filtered), t, 0.02);
  const auto p = speed_peaks(v, t, 0.02, 0.25, 0.01);
  ASSERT_EQ(p.size(), 1u);
  const auto m = without_rest(movement_segments(v, p), v, 0.005);
  const double measured = log_dimensionless_jerk(std::span<const double>(v).subspan(m[0].first, m[0].last - m[0].first + 1), rate);
  EXPECT_NEAR(measured, own, 0.05 * std::abs(own));
}

// The filter's gain at f, from a long sinusoid's amplitude in the middle (projected on sin and cos,
// so a lag would show as a cos part): |H(f)|^2 of the forward-backward Butterworth.
struct Response {
  double gain = 0, quadrature = 0;
};
Response measured_response(double f, double cutoff, double rate) {
  const int n = static_cast<int>(20.0 * rate);
  const auto t = uniform_time(n, 1.0 / rate);
  std::vector<double> x(n);
  for (int i = 0; i < n; ++i) x[i] = std::sin(2 * kPi * f * t[i]);
  const auto y = lowpass_zero_phase(x, t, cutoff);
  double s = 0, c = 0, norm = 0;
  for (int i = n / 4; i < 3 * n / 4; ++i) {  // whole periods are not needed: many periods average out
    s += y[i] * std::sin(2 * kPi * f * t[i]);
    c += y[i] * std::cos(2 * kPi * f * t[i]);
    norm += std::sin(2 * kPi * f * t[i]) * std::sin(2 * kPi * f * t[i]);
  }
  return {s / norm, c / norm};
}

TEST(LowpassZeroPhase, GainIsTheSquaredButterworthResponseWithoutLag) {
  const double rate = 1000, cutoff = 6;
  // The bilinear transform pre-warped at the cut-off: exactly 1/2 there; elsewhere the analog
  // 1 / (1 + (f/fc)^4) at the warped frequency tan(pi f / fs) / tan(pi fc / fs).
  for (const double f : {1.0, 3.0, 6.0, 12.0, 25.0}) {
    const double warped = std::tan(kPi * f / rate) / std::tan(kPi * cutoff / rate);
    const double expected = 1.0 / (1.0 + std::pow(warped, 4));
    const Response r = measured_response(f, cutoff, rate);
    EXPECT_NEAR(r.gain, expected, 2e-3 + 1e-3 * expected) << f << " Hz";
    EXPECT_NEAR(r.quadrature, 0.0, 2e-3) << f << " Hz: the filter lags";
  }
  EXPECT_NEAR(measured_response(6.0, 6.0, 1000).gain, 0.5, 2e-3);
}

TEST(LowpassZeroPhase, ConstantsAndStraightLinesPassUnchanged) {
  const auto t = uniform_time(2000, 0.001);
  std::vector<double> constant(t.size(), 0.0731), line(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) line[i] = 0.02 - 0.15 * t[i];
  const auto c = lowpass_zero_phase(constant, t, 6.0);
  const auto l = lowpass_zero_phase(line, t, 6.0);
  for (std::size_t i = 0; i < t.size(); ++i) {
    ASSERT_NEAR(c[i], 0.0731, 1e-12) << i;
    // The odd reflection continues the line; what is left is the start-up transient of a filter
    // started in the steady state of a constant: the ramp's lag through one pass (slope x sqrt 2 /
    // (2 pi fc), 5.6 mm) decayed over the 834-sample pad by the pole radius 0.9733: 5e-13 m.
    ASSERT_NEAR(l[i], line[i], 1e-11) << i;
  }
}

TEST(LowpassZeroPhase, CutoffNearNyquistOrTooFewSamplesReturnTheInput) {
  const auto t = uniform_time(100, 0.01);  // 100 Hz
  std::vector<double> x(t.size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = (i % 2) ? 1.0 : -1.0;
  EXPECT_EQ(lowpass_zero_phase(x, t, 45.0), x);
  EXPECT_EQ(lowpass_zero_phase(x, t, 0.0), x);
  EXPECT_NE(lowpass_zero_phase(x, t, 44.0), x);
  const std::vector<double> two = {1.0, 2.0};
  EXPECT_EQ(lowpass_zero_phase(two, std::vector<double>{0.0, 0.001}, 6.0), two);
}

// The case: a 186 mm reach recorded at 1 kHz with 0.05 mm of white noise per axis. On the
// raw samples the path doubles; filtered at 6 Hz it is the reach within 1%.
TEST(LowpassZeroPhase, SensorNoiseNoLongerLengthensThePath) {
  const int n = 3001;
  const auto t = uniform_time(n, 0.001);
  std::vector<Vec3> clean(n), noisy(n);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 5e-5);
  for (int i = 0; i < n; ++i) {
    const double tau = t[i] / 3.0, s = 10 * std::pow(tau, 3) - 15 * std::pow(tau, 4) + 6 * std::pow(tau, 5);  // minimum jerk
    clean[i] = {0.186 * s, 0.0, 0.1};
    noisy[i] = {clean[i][0] + noise(rng), clean[i][1] + noise(rng), clean[i][2] + noise(rng)};
  }
  EXPECT_NEAR(path_length(clean), 0.186, 1e-9);
  EXPECT_GT(path_length(noisy), 2 * 0.186);
  EXPECT_NEAR(path_length(lowpass_zero_phase(std::span<const Vec3>(noisy), t, 6.0)), 0.186, 0.01 * 0.186);
  EXPECT_NEAR(path_length(lowpass_zero_phase(std::span<const Vec3>(clean), t, 6.0)), 0.186, 1e-4 * 0.186);
}

TEST(MotionMetrics, ArraysOfDifferentLengthsAreABugError) {
  // These used to read the shorter length silently (or past the end, for movement_segments).
  const std::vector<double> t = uniform_time(10, 0.01), short_t = uniform_time(9, 0.01);
  const std::vector<double> v(10, 0.1);
  const std::vector<Vec3> p(10, Vec3{0.0, 0.0, 0.0});
  EXPECT_THROW(tip_speed(short_t, p), BugError);
  EXPECT_THROW(moving_average(v, short_t, 0.02), BugError);
  EXPECT_THROW(lowpass_zero_phase(v, short_t, 6.0), BugError);
  EXPECT_THROW(lowpass_zero_phase(std::span<const Vec3>(p), short_t, 6.0), BugError);
  EXPECT_THROW(speed_peaks(v, short_t, 0.02, 0.25, 0.01), BugError);
  EXPECT_THROW(idle_time(v, short_t, 0.005), BugError);
  const std::vector<std::size_t> past_the_end{3, 10}, backwards{5, 3};
  EXPECT_THROW(movement_segments(v, past_the_end), BugError);
  EXPECT_THROW(movement_segments(v, backwards), BugError);
  EXPECT_EQ(tip_speed(t, p).size(), 10u);  // matching lengths still pass
}

}  // namespace
}  // namespace lapknot::assess
