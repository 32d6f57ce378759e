#include "lapknot/assess/force_metrics.hpp"

#include <algorithm>
#include <cmath>

#include "lapknot/common/error.hpp"

namespace lapknot::assess {

std::vector<double> magnitudes(std::span<const Vec3> forces) {
  std::vector<double> out(forces.size());
  for (std::size_t i = 0; i < forces.size(); ++i)
    out[i] = std::sqrt(forces[i][0] * forces[i][0] + forces[i][1] * forces[i][1] + forces[i][2] * forces[i][2]);
  return out;
}

ForceStats force_stats(std::span<const double> time, std::span<const double> magnitude, double threshold,
                       std::span<const std::uint8_t> active) {
  LAPKNOT_DEMAND(time.size() == magnitude.size(), "force_stats: one time per magnitude");
  LAPKNOT_DEMAND(active.empty() || active.size() == time.size(),
                 "force_stats: the active mask is empty or one flag per sample");
  const std::size_t n = std::min(time.size(), magnitude.size());
  const bool masked = !active.empty();
  ForceStats stats;
  double integral_squared = 0.0;
  for (std::size_t i = 1; i < n; ++i) {
    if (masked && (i >= active.size() || !active[i - 1] || !active[i])) continue;
    const double dt = time[i] - time[i - 1];
    if (!(dt > 0.0)) continue;
    const double a = magnitude[i - 1], b = magnitude[i];
    stats.peak = std::max({stats.peak, a, b});
    stats.active_time += dt;
    stats.impulse += 0.5 * (a + b) * dt;
    integral_squared += (a * a + a * b + b * b) / 3.0 * dt;  // exact for a linear segment
    // Part of the segment above the threshold, from the linear crossing point.
    if (a > threshold && b > threshold) {
      stats.time_above += dt;
    } else if (a > threshold || b > threshold) {
      const double high = std::max(a, b), low = std::min(a, b);
      stats.time_above += dt * (high - threshold) / (high - low);
    }
  }
  stats.rms = stats.active_time > 0.0 ? std::sqrt(integral_squared / stats.active_time) : 0.0;
  return stats;
}

}  // namespace lapknot::assess
