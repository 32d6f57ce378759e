#include "lapknot/assess/motion_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <iterator>
#include <set>

#include "lapknot/common/error.hpp"

namespace lapknot::assess {
namespace {

double distance(const Vec3& a, const Vec3& b) {
  const double dx = b[0] - a[0], dy = b[1] - a[1], dz = b[2] - a[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

double wrap_angle(double angle) {
  constexpr double two_pi = 2.0 * std::numbers::pi;
  angle = std::remainder(angle, two_pi);  // in [-pi, pi]
  return angle;
}

}  // namespace

double path_length(std::span<const Vec3> positions) {
  double length = 0.0;
  for (std::size_t i = 1; i < positions.size(); ++i) length += distance(positions[i - 1], positions[i]);
  return length;
}

double roll_path(std::span<const double> roll) {
  double total = 0.0;
  for (std::size_t i = 1; i < roll.size(); ++i) total += std::abs(wrap_angle(roll[i] - roll[i - 1]));
  return total;
}

double direction_path(std::span<const Vec3> directions) {
  double total = 0.0;
  for (std::size_t i = 1; i < directions.size(); ++i) {
    const Vec3& a = directions[i - 1];
    const Vec3& b = directions[i];
    const double cx = a[1] * b[2] - a[2] * b[1];
    const double cy = a[2] * b[0] - a[0] * b[2];
    const double cz = a[0] * b[1] - a[1] * b[0];
    const double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    total += std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), dot);
  }
  return total;
}

double depth_travel(std::span<const double> depth) {
  double total = 0.0;
  for (std::size_t i = 1; i < depth.size(); ++i) total += std::abs(depth[i] - depth[i - 1]);
  return total;
}

std::vector<double> tip_speed(std::span<const double> time, std::span<const Vec3> positions) {
  LAPKNOT_DEMAND(time.size() == positions.size(), "tip_speed: one time per position");
  const std::size_t n = std::min(time.size(), positions.size());
  std::vector<double> speed(n, 0.0);
  if (n < 2) return speed;
  auto rate = [&](std::size_t a, std::size_t b) {
    const double dt = time[b] - time[a];
    return dt > 0.0 ? distance(positions[a], positions[b]) / dt : 0.0;
  };
  speed[0] = rate(0, 1);
  for (std::size_t i = 1; i + 1 < n; ++i) speed[i] = rate(i - 1, i + 1);
  speed[n - 1] = rate(n - 2, n - 1);
  return speed;
}

double mean_sample_rate(std::span<const double> time) {
  if (time.size() < 2) return 0.0;
  const double span = time.back() - time.front();
  return span > 0.0 ? static_cast<double>(time.size() - 1) / span : 0.0;
}

std::vector<double> moving_average(std::span<const double> values, std::span<const double> time, double window_s) {
  LAPKNOT_DEMAND(values.size() == time.size(), "moving_average: one time per value");
  const std::size_t n = values.size();
  const double rate = mean_sample_rate(time);
  std::size_t half = 0;
  if (rate > 0.0 && window_s > 0.0) half = static_cast<std::size_t>(std::floor(window_s * rate / 2.0));
  if (half == 0) return std::vector<double>(values.begin(), values.end());
  // Prefix sums make each window O(1); values are speeds of similar magnitude, so the rounding
  // of a running double sum over a million samples stays far below the metric resolution.
  std::vector<double> prefix(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + values[i];
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t lo = i >= half ? i - half : 0;
    const std::size_t hi = std::min(n - 1, i + half);
    out[i] = (prefix[hi + 1] - prefix[lo]) / static_cast<double>(hi - lo + 1);
  }
  return out;
}

std::vector<double> lowpass_zero_phase(std::span<const double> values, std::span<const double> time, double cutoff_hz) {
  LAPKNOT_DEMAND(values.size() == time.size(), "lowpass_zero_phase: one time per value");
  const std::size_t n = std::min(values.size(), time.size());
  std::vector<double> out(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(n));
  const double rate = mean_sample_rate(time.first(n));
  if (n < 3 || !(cutoff_hz > 0.0) || !(cutoff_hz < 0.45 * rate)) return out;
  // Coefficients of H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2).
  const double k = std::tan(std::numbers::pi * cutoff_hz / rate);
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * k + k * k);
  const double b0 = k * k * norm, b1 = 2.0 * b0, b2 = b0;
  const double a1 = 2.0 * (k * k - 1.0) * norm, a2 = (1.0 - std::numbers::sqrt2 * k + k * k) * norm;

  // Odd reflection about each end: 2 x[0] - x[i] before, 2 x[n-1] - x[n-1-i] after.
  const std::size_t pad = std::min(n - 1, static_cast<std::size_t>(std::ceil(5.0 * rate / cutoff_hz)));
  std::vector<double> x(n + 2 * pad);
  for (std::size_t i = 0; i < pad; ++i) x[i] = 2.0 * out[0] - out[pad - i];
  std::copy(out.begin(), out.end(), x.begin() + static_cast<std::ptrdiff_t>(pad));
  for (std::size_t i = 0; i < pad; ++i) x[pad + n + i] = 2.0 * out[n - 1] - out[n - 2 - i];

  // Transposed direct form II, started in the steady state of its first input (DC gain 1).
  auto run = [&](std::vector<double>& signal) {
    const double first = signal.front();
    double z1 = (1.0 - b0) * first, z2 = (b2 - a2) * first;
    for (double& v : signal) {
      const double in = v;
      const double y = b0 * in + z1;
      z1 = b1 * in - a1 * y + z2;
      z2 = b2 * in - a2 * y;
      v = y;
    }
  };
  run(x);
  std::reverse(x.begin(), x.end());
  run(x);
  std::reverse(x.begin(), x.end());
  std::copy(x.begin() + static_cast<std::ptrdiff_t>(pad), x.begin() + static_cast<std::ptrdiff_t>(pad + n), out.begin());
  return out;
}

std::vector<Vec3> lowpass_zero_phase(std::span<const Vec3> points, std::span<const double> time, double cutoff_hz) {
  LAPKNOT_DEMAND(points.size() == time.size(), "lowpass_zero_phase: one time per point");
  const std::size_t n = std::min(points.size(), time.size());
  std::vector<Vec3> out(points.begin(), points.begin() + static_cast<std::ptrdiff_t>(n));
  std::vector<double> axis(n);
  for (int c = 0; c < 3; ++c) {
    for (std::size_t i = 0; i < n; ++i) axis[i] = points[i][c];
    const std::vector<double> filtered = lowpass_zero_phase(axis, time.first(n), cutoff_hz);
    for (std::size_t i = 0; i < n; ++i) out[i][c] = filtered[i];
  }
  return out;
}

std::vector<std::size_t> speed_peaks(std::span<const double> speed, std::span<const double> time, double threshold,
                                     double min_separation_s, double prominence) {
  LAPKNOT_DEMAND(speed.size() == time.size(), "speed_peaks: one time per speed");
  const std::size_t n = std::min(speed.size(), time.size());
  // Peak/valley state machine with hysteresis: a peak is confirmed once the speed has fallen
  // `prominence` below it, and the next peak can only start after it has risen `prominence` above
  // the valley. Before the first and after the last sample the tool counts as at rest (speed 0),
  // so a movement cut by the task window still counts. Rounding noise and small ripple on a
  // plateau never cross the hysteresis, so they do not multiply movements.
  std::vector<std::size_t> candidates;
  const double delta = std::max(prominence, 0.0);
  bool seeking_peak = true;
  double high = 0.0, low = 0.0;
  std::size_t high_index = 0;
  bool has_high = false;
  for (std::size_t i = 0; i < n; ++i) {
    const double v = speed[i];
    if (seeking_peak) {
      if (!has_high || v > high) {
        high = v;
        high_index = i;
        has_high = true;
      }
      if (high - v > delta && high - low > delta) {
        candidates.push_back(high_index);
        seeking_peak = false;
        low = v;
      }
    } else {
      low = std::min(low, v);
      if (v - low > delta) {
        seeking_peak = true;
        high = v;
        high_index = i;
      }
    }
  }
  if (seeking_peak && has_high && high > delta && high - low > delta) candidates.push_back(high_index);
  std::erase_if(candidates, [&](std::size_t i) { return !(speed[i] > threshold); });
  if (min_separation_s <= 0.0 || candidates.size() < 2) return candidates;

  // Highest first; a candidate survives if no higher survivor lies within the separation. The
  // survivors are kept in an ordered set (by index = time order) so each check is O(log n).
  std::vector<std::size_t> by_height = candidates;
  std::stable_sort(by_height.begin(), by_height.end(),
                   [&](std::size_t a, std::size_t b) { return speed[a] > speed[b]; });
  std::set<std::size_t> kept;
  for (std::size_t index : by_height) {
    auto next = kept.lower_bound(index);
    const bool near_next = next != kept.end() && time[*next] - time[index] < min_separation_s;
    const bool near_prev = next != kept.begin() && time[index] - time[*std::prev(next)] < min_separation_s;
    if (!near_next && !near_prev) kept.insert(next, index);
  }
  return std::vector<std::size_t>(kept.begin(), kept.end());
}

std::vector<SampleRange> movement_segments(std::span<const double> speed, std::span<const std::size_t> peaks) {
  std::vector<SampleRange> segments;
  if (speed.empty()) return segments;
  for (std::size_t k = 0; k < peaks.size(); ++k) {
    LAPKNOT_DEMAND(peaks[k] < speed.size() && (k == 0 || peaks[k] > peaks[k - 1]),
                   "movement_segments: peaks must be increasing sample indices of speed");
  }
  auto slowest = [&](std::size_t from, std::size_t to) {  // argmin over [from, to]
    return static_cast<std::size_t>(std::min_element(speed.begin() + static_cast<std::ptrdiff_t>(from),
                                                     speed.begin() + static_cast<std::ptrdiff_t>(to) + 1) -
                                    speed.begin());
  };
  std::size_t start = peaks.empty() ? 0 : slowest(0, peaks[0]);
  for (std::size_t k = 0; k < peaks.size(); ++k) {
    const std::size_t end = k + 1 < peaks.size() ? slowest(peaks[k], peaks[k + 1]) : slowest(peaks[k], speed.size() - 1);
    segments.push_back({start, end});
    start = end;
  }
  return segments;
}

std::vector<SampleRange> without_rest(std::span<const SampleRange> segments, std::span<const double> speed,
                                      double rest_speed) {
  std::vector<SampleRange> out;
  for (const SampleRange& s : segments) {
    if (s.last >= speed.size() || s.first > s.last) continue;
    const auto begin = speed.begin() + static_cast<std::ptrdiff_t>(s.first);
    const std::size_t peak = s.first + static_cast<std::size_t>(
                                           std::max_element(begin, speed.begin() + static_cast<std::ptrdiff_t>(s.last) + 1) - begin);
    std::size_t first = peak, last = peak;
    while (first > s.first && speed[first] > rest_speed) --first;
    while (last < s.last && speed[last] > rest_speed) ++last;
    // On down to the foot: below the rest speed the movement still ends (a reach's last
    // millimetres per second are its own), the rest begins where the speed stops falling.
    while (first > s.first && speed[first - 1] < speed[first]) --first;
    while (last < s.last && speed[last + 1] < speed[last]) ++last;
    out.push_back({first, last});
  }
  return out;
}

double idle_time(std::span<const double> speed, std::span<const double> time, double threshold) {
  LAPKNOT_DEMAND(speed.size() == time.size(), "idle_time: one time per speed");
  const std::size_t n = std::min(speed.size(), time.size());
  double idle = 0.0;
  for (std::size_t i = 1; i < n; ++i) {
    if (speed[i - 1] < threshold && speed[i] < threshold) idle += time[i] - time[i - 1];
  }
  return idle;
}

}  // namespace lapknot::assess
