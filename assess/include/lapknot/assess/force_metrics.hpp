#pragma once
// Force statistics of a sampled force magnitude, treating the signal as piecewise linear between
// samples. Under that reading every statistic is exact: a triangle pulse sampled at its corners
// gives its impulse, RMS and time above a threshold without discretisation error.
#include <cstdint>
#include <span>
#include <vector>

#include "lapknot/assess/trace.hpp"

namespace lapknot::assess {

struct ForceStats {
  double peak = 0.0;            // N, largest sampled magnitude over the active intervals
  double rms = 0.0;             // N, sqrt(integral F^2 dt / active time); 0 if no active time
  double impulse = 0.0;         // N s, integral of F dt
  double time_above = 0.0;      // s, time with F > threshold (crossings interpolated)
  double active_time = 0.0;     // s, time over which the statistics were taken
};

// magnitude[i] >= 0 at time[i]. An interval [t_i, t_i+1] counts only when active[i] and
// active[i+1] are both set (an empty `active` means always active): for the thread this is
// "while the instrument holds it".
ForceStats force_stats(std::span<const double> time, std::span<const double> magnitude, double threshold,
                       std::span<const std::uint8_t> active = {});

// |F| per sample.
std::vector<double> magnitudes(std::span<const Vec3> forces);

}  // namespace lapknot::assess
