#pragma once
// All metrics of one attempt, as a MetricSet: the single entry point the CLI and the curriculum use.
//
// Every metric is computed over the task interval only (first grasp to knot complete by default,
// configurable per exercise), so time spent before picking up the thread does not count. Names and
// units are listed in metric_catalog() and defined in docs/metrics.md; rubrics refer to them.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lapknot/assess/metric_set.hpp"
#include "lapknot/assess/smoothness.hpp"
#include "lapknot/assess/trace.hpp"

namespace lapknot::assess {

enum class TaskStart { first_grasp, first_sample };
// knot_complete falls back to the last event, and that to the last sample, when absent.
enum class TaskEnd { knot_complete, last_event, last_sample };

struct MetricOptions {
  TaskStart task_start = TaskStart::first_grasp;
  TaskEnd task_end = TaskEnd::knot_complete;
  // Tip positions are low-pass filtered (zero-phase Butterworth, lowpass_zero_phase) before path
  // length, speed, movements, idle time and smoothness: on raw 1 kHz samples, 0.05 mm of sensor
  // noise made 186 mm of path 665 mm. 0 uses the raw positions.
  double position_lowpass_hz = 6.0;
  // <side>.tremor is the RMS of the tip motion between position_lowpass_hz and this (physiological
  // tremor is 8-12 Hz); white sensor noise above it does not count.
  double tremor_band_hz = 15.0;
  // Speed is smoothed again before peaks and idle time are read.
  double speed_smoothing_s = 0.02;
  double movement_speed_threshold = 0.02;  // m/s, a movement is a speed peak above this...
  double movement_min_separation_s = 0.25; // ...at least this far from a higher one...
  double movement_prominence = 0.01;       // m/s, ...standing this far above the valleys around it
  double idle_speed_threshold = 0.005;     // m/s, below this the tool is idle
  std::vector<int> speed_peak_thresholds_mm_s = {100, 200};  // whole mm/s (they name metrics)
  double thread_force_threshold = 3.0;     // N, between expert (2.6) and novice (4.7) peak means
  double tissue_force_threshold = 2.5;     // N
  // Error counts (issue 22.3; docs/metrics.md, "Errors"). An excess-force episode begins above
  // tissue_force_threshold and ends below this (hysteresis: a force hovering at the threshold is one).
  double tissue_force_release = 2.0;       // N
  double tissue_force_smoothing_s = 0.02;  // s, centred moving average of |F| before episodes are read
  // A jaw closure: the opening falls below grasp_close_below, having risen above grasp_open_above
  // since the last one (the loop's GraspParams). A closure is a missed grasp when it forms no grasp
  // and the thread or needle was within missed_grasp_distance of the jaws as they closed.
  double grasp_close_below = 0.2;
  double grasp_open_above = 0.35;
  double missed_grasp_distance = 5e-3;     // m
  double regrasp_window_s = 1.0;           // s, a grasp this soon after the same hand let the same object go
  // Instrument collisions: an episode begins when the two instruments' surfaces come within
  // collision_contact_gap and ends when they are collision_release_gap apart again.
  double collision_contact_gap = 0.0;      // m
  double collision_release_gap = 1e-3;     // m
  double knot_slip_tolerance = 0.001;      // m, more slip than this makes the knot insecure
  SparcOptions sparc;
  // The whole task's SPARC is taken on the speed at this rate (sparc_resampled): a 600 s task at
  // 1 kHz would otherwise outgrow the FFT's padding. The per-movement SPARC uses the full rate.
  double sparc_resample_hz = 50.0;
  std::optional<KnotType> required_knot;   // if set, adds knot.type_correct
};

struct TaskInterval {
  double start = 0.0;  // s
  double end = 0.0;    // s
};

TaskInterval task_interval(const AttemptTrace& trace, const MetricOptions& options);

// expert: a reference attempt of the same exercise for economy of motion (null: no economy metrics).
MetricSet compute_metrics(const AttemptTrace& trace, const MetricOptions& options = {},
                          const AttemptTrace* expert = nullptr);

// economy.path_length and economy.time of `trainee` against an expert's metric set computed with
// the same options (so a reference attempt is computed once, not per trainee). NaN where the
// expert lacks the metric or it is zero.
void add_economy_metrics(MetricSet& trainee, const MetricSet& expert);

struct MetricInfo {
  std::string name;        // "left.path_length"; "<side>." stands for "left." and "right."
  std::string unit;
  std::string definition;  // one line; docs/metrics.md has the full text and the source
};

// Every metric compute_metrics can produce. Speed-peak names carry their threshold:
// "<side>.speed_peaks_over_<T>_mm_s".
const std::vector<MetricInfo>& metric_catalog();
bool is_known_metric(std::string_view name);
std::string speed_peak_metric_name(std::string_view side, int threshold_mm_s);

}  // namespace lapknot::assess
