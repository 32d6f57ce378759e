#include "lapknot/assess/smoothness.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lapknot::assess {
namespace {

// domain.md section 5: v = exp(-5 t^2), t from -1 in steps of 0.01 up to but excluding 1 (200
// samples, as numpy's arange(-1, 1, 0.01)), fs = 100 Hz.
std::vector<double> reference_profile() {
  std::vector<double> v;
  for (int i = 0; i < 200; ++i) {
    const double t = -1.0 + 0.01 * i;
    v.push_back(std::exp(-5.0 * t * t));
  }
  return v;
}

// The published values have 5 decimals, so half a unit in the last place is the tolerance.
TEST(Smoothness, SparcMatchesTheReferenceVector) {
  EXPECT_NEAR(sparc(reference_profile(), 100.0), -1.41403, 0.5e-5);
}

TEST(Smoothness, DirectSpectrumAgreesWithTheFft) {
  // Same bins by two algorithms: agreement to 1e-9 shows neither has a bookkeeping error (rounding
  // alone is near 1e-13 here).
  SparcOptions fft, direct;
  fft.method = SpectrumMethod::fft;
  direct.method = SpectrumMethod::direct;
  EXPECT_NEAR(sparc(reference_profile(), 100.0, direct), sparc(reference_profile(), 100.0, fft), 1e-9);
  EXPECT_NEAR(sparc(reference_profile(), 100.0, direct), -1.41403, 0.5e-5);
  std::vector<double> bumpy;
  for (int i = 0; i < 700; ++i) bumpy.push_back(1.0 + std::sin(i * 0.05) + 0.5 * std::sin(i * 0.31));
  EXPECT_NEAR(sparc(bumpy, 1000.0, direct), sparc(bumpy, 1000.0, fft), 1e-9);
  // Negative samples: direct falls back to the FFT (DC is then not the maximum).
  std::vector<double> signed_profile = bumpy;
  for (double& v : signed_profile) v -= 1.2;
  EXPECT_EQ(sparc(signed_profile, 1000.0, direct), sparc(signed_profile, 1000.0, fft));
}

TEST(Smoothness, DimensionlessJerkMatchesTheReferenceVector) {
  EXPECT_NEAR(dimensionless_jerk(reference_profile(), 100.0), -335.74684, 0.5e-5);
  EXPECT_NEAR(log_dimensionless_jerk(reference_profile(), 100.0), -5.81636, 0.5e-5);
}

TEST(Smoothness, BothAreInvariantToTheSpeedScale) {
  std::vector<double> v = reference_profile();
  for (double& x : v) x *= 37.5;
  // Normalisation by the peak makes both dimensionless; only rounding differs.
  EXPECT_NEAR(sparc(v, 100.0), -1.41403, 0.5e-5);
  EXPECT_NEAR(dimensionless_jerk(v, 100.0), -335.74684, 1e-6 * 335.0);
}

TEST(Smoothness, TwoSubmovementsAreLessSmoothThanOne) {
  std::vector<double> one, two;
  for (int i = 0; i < 400; ++i) {
    const double t = -2.0 + 0.01 * i;
    one.push_back(std::exp(-1.25 * t * t));  // one bell over 4 s
    two.push_back(std::exp(-5.0 * (t + 1) * (t + 1)) + std::exp(-5.0 * (t - 1) * (t - 1)));
  }
  EXPECT_LT(sparc(two, 100.0), sparc(one, 100.0));
  EXPECT_LT(log_dimensionless_jerk(two, 100.0), log_dimensionless_jerk(one, 100.0));
}

TEST(Smoothness, UndefinedProfilesGiveNaN) {
  const std::vector<double> still(100, 0.0);
  EXPECT_TRUE(std::isnan(sparc(still, 100.0)));
  EXPECT_TRUE(std::isnan(dimensionless_jerk(still, 100.0)));
  EXPECT_TRUE(std::isnan(log_dimensionless_jerk(still, 100.0)));
  const std::vector<double> two_samples = {1.0, 2.0};
  EXPECT_TRUE(std::isnan(dimensionless_jerk(two_samples, 100.0)));
  EXPECT_TRUE(std::isnan(sparc(reference_profile(), 0.0)));
}

TEST(Smoothness, CappedPaddingStillResolvesALongMovement) {
  // A 20 s bell at 1 kHz (2^15 samples after rounding up): full padding is 2^19 points, the cap
  // here allows 2^17 (padding level 2 instead of 4). The spectrum is then sampled at 0.008 Hz
  // instead of 0.002 Hz, still fine against a bandwidth of about 0.3 Hz; measured change 0.06%.
  std::vector<double> v;
  for (int i = 0; i < 20000; ++i) {
    const double t = -10.0 + 0.001 * i;
    v.push_back(std::exp(-0.05 * t * t));
  }
  SparcOptions capped;
  capped.max_fft_length = std::size_t{1} << 17;
  const double full = sparc(v, 1000.0);
  EXPECT_NEAR(sparc(v, 1000.0, capped), full, 0.002 * std::abs(full));
  // SPARC ignores the time scale: this bell is the reference one stretched 10 times and sampled
  // 10 times faster, so it matches the reference vector to the same 5 decimals (seen: -1.414065).
  EXPECT_NEAR(full, -1.41403, 1e-4);
}

// Issue 22.2: whole-task SPARC of a long recording. 240 s at 1 kHz of 60 bells of varied height and
// width, one every 4 s: sparc() at its default cap (2^20 points) pads only to level 2, the
// reference pads to level 4 (2^22 points). Taken at 50 Hz (the speed is band-limited far below 25 Hz)
// the spectrum below the 10 Hz cut-off is the same, and level 4 fits in 2^18 points.
TEST(Smoothness, ResampledSparcOfALongRecordingMatchesTheFullyPaddedOne) {
  const double rate = 1000;
  std::vector<double> v(240000);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double t = static_cast<double>(i) / rate;
    const double centre = 4.0 * std::floor(t / 4.0) + 2.0;
    const int k = static_cast<int>(t / 4.0);
    const double height = 0.6 + 0.4 * std::sin(1.7 * k), width = 0.25 + 0.1 * std::cos(2.3 * k);
    v[i] = height * std::exp(-(t - centre) * (t - centre) / (2 * width * width));
  }
  SparcOptions reference_options;
  reference_options.max_fft_length = std::size_t{1} << 22;
  const double reference = sparc(v, rate, reference_options);
  const double capped = sparc(v, rate);
  const double resampled = sparc_resampled(v, rate, 50.0);
  // Measured: reference -27.402, capped -24.760 (9.6% off), resampled -27.494 (0.3% off).
  EXPECT_GT(std::abs(capped - reference), 0.05 * std::abs(reference)) << "the control: the cap costs resolution";
  EXPECT_NEAR(resampled, reference, 0.01 * std::abs(reference));
  EXPECT_EQ(sparc_resampled(v, rate, 600.0), sparc(v, rate));  // k = 1: sparc() itself
}

}  // namespace
}  // namespace lapknot::assess
