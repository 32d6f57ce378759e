#pragma once
// Movement smoothness from a uniformly sampled speed profile: SPARC and (log) dimensionless jerk.
//
// Both follow Balasubramanian et al. (2012, 2015). The exact discretisation is pinned by the test
// vectors of domain.md section 5 (v = exp(-5 t^2) sampled at 100 Hz from t = -1 s in steps of
// 0.01 s up to but excluding 1 s, i.e. 200 samples):
//   SPARC = -1.41403, dimensionless jerk = -335.74684, LDLJ = -5.81636.
// Dimensionless jerk uses the duration N/fs (not (N-1)/fs), the second forward difference of the
// speed divided by dt^2, and a rectangle-rule integral (sum * dt); docs/metrics.md shows why.
#include <cstddef>
#include <span>

namespace lapknot::assess {

// How the low end of the padded spectrum is obtained. Both give the same numbers (to rounding,
// tested); automatic picks the cheaper. direct needs a profile without negative samples (it
// takes the DC bin as the spectrum's maximum) and falls back to the FFT otherwise.
enum class SpectrumMethod { automatic, fft, direct };

struct SparcOptions {
  int pad_level = 4;                  // FFT length 2^(ceil(log2 N) + pad_level)
  double cutoff_hz = 10.0;            // upper bound of the spectrum considered
  double amplitude_threshold = 0.05;  // adaptive cut-off: last bin at or above this magnitude
  // Long recordings: padding stops growing once the FFT has this many points (but the FFT is never
  // shorter than the signal's next power of two). At 1 kHz, 2^20 points resolve 0.001 Hz, far finer
  // than the spectrum of any hand movement needs.
  std::size_t max_fft_length = std::size_t{1} << 20;
  SpectrumMethod method = SpectrumMethod::automatic;
};

// Spectral arc length; NaN for fewer than 2 samples or a profile that is zero everywhere.
double sparc(std::span<const double> speed, double sample_rate_hz, const SparcOptions& options = {});

// SPARC of a long profile that is band-limited well below resample_hz / 2 (compute_metrics filters
// the positions at 6 Hz first): the profile is taken every k-th sample, k the largest whole number
// with sample_rate_hz / k >= resample_hz, and sparc() runs on that. SPARC reads the spectrum only up
// to its cut-off (10 Hz), so nothing it reads is lost; the FFT is k times shorter, so the padding of
// SparcOptions stays at its level up to k times longer recordings than max_fft_length allows at
// the full rate. k < 2 is sparc() itself.
double sparc_resampled(std::span<const double> speed, double sample_rate_hz, double resample_hz,
                       const SparcOptions& options = {});

// -(N/fs)^3 / v_peak^2 * sum((second difference of v / dt^2)^2) * dt; NaN for fewer than 3 samples
// or a zero profile. Always <= 0: smoother movements are closer to zero.
double dimensionless_jerk(std::span<const double> speed, double sample_rate_hz);

// -ln|dimensionless jerk|; NaN where that is NaN or zero.
double log_dimensionless_jerk(std::span<const double> speed, double sample_rate_hz);

}  // namespace lapknot::assess
