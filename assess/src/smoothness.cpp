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

constexpr double kUndefined = std::numeric_limits<double>::quiet_NaN();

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
  // directly (not by repeated multiplication) keeps rounding error from accumulating. Per-movement
  // SPARC calls this hundreds of times with the same few lengths, and the sines and cosines cost
  // more than the transform, so the last table is kept per thread.
  thread_local std::vector<std::complex<double>> twiddle;
  if (twiddle.size() != n / 2) {
    twiddle.resize(n / 2);
    for (std::size_t k = 0; k < n / 2; ++k) {
      const double angle = -2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
      twiddle[k] = {std::cos(angle), std::sin(angle)};
    }
  }
  // Raw pointers: through the thread_local vector the compiler would reload its data pointer after
  // every store into `data` (they might alias), which triples the cost of the loop.
  const std::complex<double>* tw = twiddle.data();
  std::complex<double>* d = data.data();
  for (std::size_t half = 1; half < n; half <<= 1) {
    const std::size_t stride = n / (2 * half);
    for (std::size_t start = 0; start < n; start += 2 * half) {
      for (std::size_t k = 0; k < half; ++k) {
        // The product written out: std::complex's operator* checks for NaN/infinity results
        // (C99 Annex G), which makes it several times slower; our inputs are finite.
        const std::complex<double> w = tw[k * stride], x = d[start + k + half];
        const std::complex<double> odd(w.real() * x.real() - w.imag() * x.imag(),
                                       w.real() * x.imag() + w.imag() * x.real());
        d[start + k + half] = d[start + k] - odd;
        d[start + k] += odd;
      }
    }
  }
}

// Magnitudes of DFT bins 0..bins-1 of `v` zero-padded to fft_length points, one Goertzel
// recurrence per bin. The loop runs over bins innermost so the compiler can vectorise it, and the
// final magnitude uses |X|^2 = (s1 - s2)^2 + 4 sin^2(w/2) s1 s2, which avoids the cancellation of
// the textbook s1^2 + s2^2 - 2 cos(w) s1 s2 at the low frequencies SPARC looks at.
std::vector<double> low_bin_magnitudes(std::span<const double> v, std::size_t fft_length, std::size_t bins) {
  std::vector<double> coefficient(bins), sin_half_squared(bins), s1(bins, 0.0), s2(bins, 0.0);
  for (std::size_t k = 0; k < bins; ++k) {
    const double omega = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(fft_length);
    coefficient[k] = 2.0 * std::cos(omega);
    sin_half_squared[k] = 4.0 * std::sin(omega / 2) * std::sin(omega / 2);
  }
  double* a = s1.data();
  double* b = s2.data();
  const double* c = coefficient.data();
  for (double x : v) {
    for (std::size_t k = 0; k < bins; ++k) {
      const double next = x + c[k] * a[k] - b[k];
      b[k] = a[k];
      a[k] = next;
    }
  }
  std::vector<double> magnitude(bins);
  for (std::size_t k = 0; k < bins; ++k) {
    const double difference = a[k] - b[k];
    magnitude[k] = std::sqrt(std::max(0.0, difference * difference + sin_half_squared[k] * a[k] * b[k]));
  }
  return magnitude;
}

}  // namespace

double sparc(std::span<const double> speed, double sample_rate_hz, const SparcOptions& options) {
  const std::size_t n = speed.size();
  if (n < 2 || !(sample_rate_hz > 0.0)) return kUndefined;
  const std::size_t unpadded = std::bit_ceil(n);
  std::size_t fft_length = unpadded << std::max(options.pad_level, 0);
  fft_length = std::max(unpadded, std::min(fft_length, std::bit_ceil(options.max_fft_length)));

  const double bin_hz = sample_rate_hz / static_cast<double>(fft_length);
  // Bins with frequency <= cut-off (same comparison as k * bin_hz <= fc).
  std::size_t bins = 1;
  while (bins < fft_length && static_cast<double>(bins) * bin_hz <= options.cutoff_hz) ++bins;

  // Normalisation is by the largest magnitude over the whole spectrum. For a profile with no
  // negative sample that is the DC bin (|sum v e^..| <= sum |v| = X_0), so only the bins up to
  // the cut-off are needed; they come from the direct recurrence when that is cheaper than the
  // FFT (short movements: n * bins well below fft_length * log2(fft_length)).
  const bool non_negative = std::all_of(speed.begin(), speed.end(), [](double v) { return v >= 0.0; });
  const double direct_cost = static_cast<double>(n) * static_cast<double>(bins);
  const double fft_cost = static_cast<double>(fft_length) * std::log2(static_cast<double>(fft_length)) * 2.0;
  bool direct = non_negative && direct_cost < fft_cost;
  if (options.method == SpectrumMethod::fft) direct = false;
  if (options.method == SpectrumMethod::direct) direct = non_negative;

  std::vector<double> magnitude;
  double peak = 0.0;
  if (direct) {
    magnitude = low_bin_magnitudes(speed, fft_length, bins);
    peak = magnitude[0];
  } else {
    std::vector<std::complex<double>> spectrum(fft_length);
    for (std::size_t i = 0; i < n; ++i) spectrum[i] = speed[i];
    fft_in_place(spectrum);
    for (const auto& c : spectrum) peak = std::max(peak, std::abs(c));
    magnitude.resize(bins);
    for (std::size_t k = 0; k < bins; ++k) magnitude[k] = std::abs(spectrum[k]);
  }
  if (!(peak > 0.0)) return kUndefined;
  for (double& m : magnitude) m /= peak;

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

double sparc_resampled(std::span<const double> speed, double sample_rate_hz, double resample_hz, const SparcOptions& options) {
  const double ratio = resample_hz > 0.0 ? sample_rate_hz / resample_hz : 0.0;
  if (!(ratio >= 2.0)) return sparc(speed, sample_rate_hz, options);
  const auto k = static_cast<std::size_t>(std::floor(ratio));
  std::vector<double> taken;
  taken.reserve(speed.size() / k + 1);
  for (std::size_t i = 0; i < speed.size(); i += k) taken.push_back(speed[i]);
  return sparc(taken, sample_rate_hz / static_cast<double>(k), options);
}

double dimensionless_jerk(std::span<const double> speed, double sample_rate_hz) {
  const std::size_t n = speed.size();
  if (n < 3 || !(sample_rate_hz > 0.0)) return kUndefined;
  const double dt = 1.0 / sample_rate_hz;
  double peak = 0.0;
  for (double v : speed) peak = std::max(peak, std::abs(v));
  if (!(peak > 0.0)) return kUndefined;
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
  if (std::isnan(jerk) || jerk == 0.0) return kUndefined;
  return -std::log(std::abs(jerk));
}

}  // namespace lapknot::assess
