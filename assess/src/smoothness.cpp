// SPARC needs the magnitude spectrum of a zero-padded signal. We only look at bins up to the
// cut-off frequency, but an in-place radix-2 FFT of the whole padded signal is still the cheapest
// way to get them for recordings of up to a million samples (O(n log n), one allocation).
#include "lapknot/assess/smoothness.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <vector>

namespace lapknot::assess {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// In-place iterative radix-2 decimation-in-time FFT; data.size() must be a power of two.
void fft_in_place(std::vector<std::complex<double>>& data) {
  const std::size_t n = data.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {  // bit-reversal permutation
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(data[i], data[j]);
  }
  // Twiddles for the largest stage, reused by striding for the smaller ones; computing each one
  // directly (not by repeated multiplication) keeps rounding error from accumulating.
  std::vector<std::complex<double>> twiddle(n / 2);
  for (std::size_t k = 0; k < n / 2; ++k) {
    const double angle = -2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
    twiddle[k] = {std::cos(angle), std::sin(angle)};
  }
  for (std::size_t half = 1; half < n; half <<= 1) {
    const std::size_t stride = n / (2 * half);
    for (std::size_t start = 0; start < n; start += 2 * half) {
      for (std::size_t k = 0; k < half; ++k) {
        const std::complex<double> odd = data[start + k + half] * twiddle[k * stride];
        data[start + k + half] = data[start + k] - odd;
        data[start + k] += odd;
      }
    }
  }
}

}  // namespace

double sparc(std::span<const double> speed, double sample_rate_hz, const SparcOptions& options) {
  const std::size_t n = speed.size();
  if (n < 2 || !(sample_rate_hz > 0.0)) return kNaN;
  const std::size_t unpadded = std::bit_ceil(n);
  std::size_t fft_length = unpadded << std::max(options.pad_level, 0);
  fft_length = std::max(unpadded, std::min(fft_length, std::bit_ceil(options.max_fft_length)));

  std::vector<std::complex<double>> spectrum(fft_length);
  for (std::size_t i = 0; i < n; ++i) spectrum[i] = speed[i];
  fft_in_place(spectrum);

  // Normalise by the largest magnitude over the whole spectrum (for a non-negative speed profile
  // that is the DC bin, but we do not rely on it).
  double peak = 0.0;
  for (const auto& c : spectrum) peak = std::max(peak, std::abs(c));
  if (!(peak > 0.0)) return kNaN;

  const double bin_hz = sample_rate_hz / static_cast<double>(fft_length);
  // Bins with frequency <= cut-off (same comparison as k * bin_hz <= fc).
  std::size_t last_in_band = 0;
  while (last_in_band + 1 < fft_length && static_cast<double>(last_in_band + 1) * bin_hz <= options.cutoff_hz)
    ++last_in_band;
  std::vector<double> magnitude(last_in_band + 1);
  for (std::size_t k = 0; k <= last_in_band; ++k) magnitude[k] = std::abs(spectrum[k]) / peak;

  // Adaptive cut-off: keep the span from the first to the last bin at or above the threshold.
  std::size_t first = 0, last = 0;
  bool any = false;
  for (std::size_t k = 0; k < magnitude.size(); ++k) {
    if (magnitude[k] >= options.amplitude_threshold) {
      if (!any) first = k;
      last = k;
      any = true;
    }
  }
  if (!any || last == first) return 0.0;  // a single bin has no arc

  const double band_width = static_cast<double>(last - first) * bin_hz;
  const double step = bin_hz / band_width;  // frequency step, normalised to the band
  double arc = 0.0;
  for (std::size_t k = first; k < last; ++k) arc += std::hypot(step, magnitude[k + 1] - magnitude[k]);
  return -arc;
}

double dimensionless_jerk(std::span<const double> speed, double sample_rate_hz) {
  const std::size_t n = speed.size();
  if (n < 3 || !(sample_rate_hz > 0.0)) return kNaN;
  const double dt = 1.0 / sample_rate_hz;
  double peak = 0.0;
  for (double v : speed) peak = std::max(peak, std::abs(v));
  if (!(peak > 0.0)) return kNaN;
  double sum_squared = 0.0;
  for (std::size_t i = 0; i + 2 < n; ++i) {
    const double jerk = (speed[i + 2] - 2.0 * speed[i + 1] + speed[i]) / (dt * dt);
    sum_squared += jerk * jerk;
  }
  const double duration = static_cast<double>(n) * dt;
  return -(duration * duration * duration) / (peak * peak) * sum_squared * dt;
}

double log_dimensionless_jerk(std::span<const double> speed, double sample_rate_hz) {
  const double jerk = dimensionless_jerk(speed, sample_rate_hz);
  if (std::isnan(jerk) || jerk == 0.0) return kNaN;
  return -std::log(std::abs(jerk));
}

}  // namespace lapknot::assess
