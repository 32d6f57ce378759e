#pragma once
// Motion metrics of one instrument: building blocks, each a pure function of sampled arrays.
//
// Inputs are SI (m, s, rad); results are SI as well, the metric set converts to mm for people.
// Time stamps may be irregular: derivatives and durations use the actual time differences.
#include <cstddef>
#include <span>
#include <vector>

#include "lapknot/assess/trace.hpp"

namespace lapknot::assess {

// Sum of |p[i+1] - p[i]| (m).
double path_length(std::span<const Vec3> positions);

// Sum of |roll[i+1] - roll[i]| with each step wrapped to (-pi, pi], so a recording that wraps roll
// at +-pi does not count a full turn (rad).
double roll_path(std::span<const double> roll);

// Sum of the angles between successive trocar directions (rad); directions need not be exactly
// unit length, the angle is atan2(|a x b|, a . b), accurate for small and large angles alike.
double direction_path(std::span<const Vec3> directions);

// Sum of |depth[i+1] - depth[i]| (m).
double depth_travel(std::span<const double> depth);

// Tip speed at every sample (m/s): central differences inside, one-sided at the ends.
std::vector<double> tip_speed(std::span<const double> time, std::span<const Vec3> positions);

// Centred moving average over about window_s seconds (an odd number of samples, at least 1, from the
// mean sample interval); the window shrinks at the ends. O(n) with a running sum.
std::vector<double> moving_average(std::span<const double> values, std::span<const double> time, double window_s);

// Zero-phase low-pass: a second-order Butterworth (bilinear transform, pre-warped so the cut-off is
// exact) run forwards and then backwards, so there is no lag and the gain is |H|^2: 1 at DC, 1/2 at
// `cutoff_hz`, 1 / (1 + (f/fc)^4) in between for f well below the sample rate. The sample rate is
// the mean one. The ends are padded with the signal's odd reflection (five periods of the cut-off)
// and the filter starts in its steady state, so a constant or a straight line passes unchanged.
// A cut-off at or above 0.45 times the sample rate, or fewer than 3 samples, returns the input.
std::vector<double> lowpass_zero_phase(std::span<const double> values, std::span<const double> time, double cutoff_hz);
// The same per coordinate of a point track.
std::vector<Vec3> lowpass_zero_phase(std::span<const Vec3> points, std::span<const double> time, double cutoff_hz);

// Indices of speed peaks, in time order: maxima that stand at least `prominence` (m/s) above the
// valleys on both sides (the tool is taken as at rest before and after the span), higher than
// `threshold`, kept greedily from the highest so that no two are closer than `min_separation_s`.
std::vector<std::size_t> speed_peaks(std::span<const double> speed, std::span<const double> time, double threshold,
                                     double min_separation_s, double prominence);

// Sample ranges [first, last] (inclusive) of the movements around `peaks` (sorted indices): each
// runs from the slowest sample between the previous peak (or the start) and its peak to the
// slowest sample between its peak and the next one (or the end). Neighbours share a boundary.
struct SampleRange {
  std::size_t first = 0;
  std::size_t last = 0;
};
std::vector<SampleRange> movement_segments(std::span<const double> speed, std::span<const std::size_t> peaks);

// The segments without the rest around them: from its peak, each runs out to where the speed is at
// or below `rest_speed` (m/s), then on while the speed still falls (the foot of the movement), and
// no further; the segment's own ends bound it. Smoothness per movement is then that of the movement: a reach
// with seconds of rest counted in read -7.41 in LDLJ against its own -5.32 (issue 22).
std::vector<SampleRange> without_rest(std::span<const SampleRange> segments, std::span<const double> speed,
                                      double rest_speed);

// Time (s) spent in intervals [t_i, t_i+1] where the speed at both ends is below `threshold`.
double idle_time(std::span<const double> speed, std::span<const double> time, double threshold);

// Mean sample rate (Hz) over the span: (n - 1) / (t_last - t_first); 0 if undefined.
double mean_sample_rate(std::span<const double> time);

}  // namespace lapknot::assess
