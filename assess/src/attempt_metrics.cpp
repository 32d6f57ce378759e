// compute_metrics runs each building block over the task window of every track. Each track is
// sliced once by binary search on its time stamps; the speed profile is computed once per
// instrument and shared by movements, idle time, speed peaks and smoothness.
#include "lapknot/assess/attempt_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <span>

#include "lapknot/assess/accuracy.hpp"
#include "lapknot/assess/error_metrics.hpp"
#include "lapknot/assess/force_metrics.hpp"
#include "lapknot/assess/motion_metrics.hpp"

namespace lapknot::assess {
namespace {

constexpr double kMm = 1000.0;  // m -> mm
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kSides[2] = {"left", "right"};

struct Window {
  std::size_t begin = 0, end = 0;  // [begin, end) sample indices
  std::size_t size() const { return end - begin; }
};

Window window_of(const std::vector<double>& time, const TaskInterval& interval) {
  const auto lo = std::lower_bound(time.begin(), time.end(), interval.start);
  const auto hi = std::upper_bound(lo, time.end(), interval.end);
  return {static_cast<std::size_t>(lo - time.begin()), static_cast<std::size_t>(hi - time.begin())};
}

template <typename T>
std::span<const T> slice(const std::vector<T>& values, const Window& w) {
  if (values.size() < w.end) return {};  // shape mismatch: validate_trace reports it
  return std::span<const T>(values).subspan(w.begin, w.size());
}

double ratio(double a, double b) { return b != 0.0 ? a / b : kNaN; }

bool has_event(const AttemptTrace& trace, EventKind kind) {
  return std::any_of(trace.events.begin(), trace.events.end(), [&](const Event& e) { return e.kind == kind; });
}

std::string prefixed(int side, const char* name) { return std::string(kSides[side]) + "." + name; }

}  // namespace

std::string speed_peak_metric_name(std::string_view side, int threshold_mm_s) {
  return std::string(side) + ".speed_peaks_over_" + std::to_string(threshold_mm_s) + "_mm_s";
}

TaskInterval task_interval(const AttemptTrace& trace, const MetricOptions& options) {
  double first_sample = std::numeric_limits<double>::infinity();
  double last_sample = -std::numeric_limits<double>::infinity();
  for (const InstrumentTrack& t : trace.instruments) {
    if (t.time.empty()) continue;
    first_sample = std::min(first_sample, t.time.front());
    last_sample = std::max(last_sample, t.time.back());
  }
  if (!std::isfinite(first_sample)) first_sample = last_sample = 0.0;

  TaskInterval interval{first_sample, last_sample};
  if (options.task_start == TaskStart::first_grasp) {
    for (const Event& e : trace.events) {
      if (e.kind == EventKind::grasp) {
        interval.start = e.time;
        break;
      }
    }
  }
  if (options.task_end != TaskEnd::last_sample && !trace.events.empty()) {
    interval.end = trace.events.back().time;
    if (options.task_end == TaskEnd::knot_complete) {
      for (const Event& e : trace.events) {
        if (e.kind == EventKind::knot_complete && e.time >= interval.start) {
          interval.end = e.time;
          break;
        }
      }
    }
  }
  interval.end = std::max(interval.end, interval.start);
  return interval;
}

namespace {

// Per-instrument motion and thread force. Returns the path length (m) for the totals.
double add_instrument_metrics(MetricSet& set, int side, const InstrumentTrack& track, const TaskInterval& interval,
                              const MetricOptions& options, double& max_thread_force) {
  const Window w = window_of(track.time, interval);
  const auto time = slice(track.time, w);
  // The whole track is filtered, then cut to the task window: the filter's end effects stay at the
  // ends of the recording, not at the grasp that starts the task.
  const std::vector<Vec3> filtered_tip = lowpass_zero_phase(track.tip_position, track.time, options.position_lowpass_hz);
  const auto tip = slice(filtered_tip, w);
  // Tremor: what lies between the motion band and the sensor noise, the RMS distance between the
  // positions filtered at tremor_band_hz and at position_lowpass_hz.
  if (options.position_lowpass_hz > 0 && options.tremor_band_hz > options.position_lowpass_hz) {
    const std::vector<Vec3> band_tip = lowpass_zero_phase(track.tip_position, track.time, options.tremor_band_hz);
    const auto band = slice(band_tip, w);
    double sum = 0.0;
    for (std::size_t i = 0; i < band.size() && i < tip.size(); ++i) {
      for (int c = 0; c < 3; ++c) sum += (band[i][c] - tip[i][c]) * (band[i][c] - tip[i][c]);
    }
    set.set(prefixed(side, "tremor"), band.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(band.size())) * kMm, "mm");
  }

  const double path = path_length(tip);
  const double duration = time.size() >= 2 ? time.back() - time.front() : 0.0;
  set.set(prefixed(side, "path_length"), path * kMm, "mm");
  set.set(prefixed(side, "roll_path"), roll_path(slice(track.roll, w)), "rad");
  set.set(prefixed(side, "direction_path"), direction_path(slice(track.trocar_direction, w)), "rad");
  set.set(prefixed(side, "depth_travel"), depth_travel(slice(track.insertion_depth, w)) * kMm, "mm");

  const std::vector<double> speed = moving_average(tip_speed(time, tip), time, options.speed_smoothing_s);
  const auto movements = speed_peaks(speed, time, options.movement_speed_threshold, options.movement_min_separation_s,
                                     options.movement_prominence);
  set.set(prefixed(side, "movements"), static_cast<double>(movements.size()), "count");
  set.set(prefixed(side, "idle_time"), idle_time(speed, time, options.idle_speed_threshold), "s");
  set.set(prefixed(side, "mean_speed"), duration > 0.0 ? path / duration * kMm : 0.0, "mm/s");
  set.set(prefixed(side, "peak_speed"), speed.empty() ? 0.0 : *std::max_element(speed.begin(), speed.end()) * kMm,
          "mm/s");
  for (int threshold_mm_s : options.speed_peak_thresholds_mm_s) {
    const auto peaks = speed_peaks(speed, time, threshold_mm_s / kMm, options.movement_min_separation_s,
                                   options.movement_prominence);
    set.set(speed_peak_metric_name(kSides[side], threshold_mm_s), static_cast<double>(peaks.size()), "count");
  }
  const double rate = mean_sample_rate(time);
  set.set(prefixed(side, "sparc"), sparc_resampled(speed, rate, options.sparc_resample_hz, options.sparc), "");
  set.set(prefixed(side, "ldlj"), log_dimensionless_jerk(speed, rate), "");
  // Both measures were defined for one discrete movement; over a whole task LDLJ grows with the
  // task's length. The per-movement means compare attempts of different lengths fairly.
  double sparc_sum = 0.0, ldlj_sum = 0.0;
  int sparc_count = 0, ldlj_count = 0;
  for (const SampleRange& segment : without_rest(movement_segments(speed, movements), speed, options.idle_speed_threshold)) {
    const std::span<const double> piece(speed.data() + segment.first, segment.last - segment.first + 1);
    const double s = sparc(piece, rate, options.sparc), l = log_dimensionless_jerk(piece, rate);
    if (std::isfinite(s)) sparc_sum += s, ++sparc_count;
    if (std::isfinite(l)) ldlj_sum += l, ++ldlj_count;
  }
  set.set(prefixed(side, "sparc_per_movement"), sparc_count ? sparc_sum / sparc_count : kNaN, "");
  set.set(prefixed(side, "ldlj_per_movement"), ldlj_count ? ldlj_sum / ldlj_count : kNaN, "");

  const std::vector<double> force = magnitudes(slice(track.thread_force, w));
  const ForceStats stats = force_stats(time, force, options.thread_force_threshold, slice(track.grasping, w));
  set.set(prefixed(side, "thread_force_peak"), stats.peak, "N");
  set.set(prefixed(side, "thread_force_rms"), stats.rms, "N");
  set.set(prefixed(side, "thread_force_impulse"), stats.impulse, "N s");
  set.set(prefixed(side, "thread_force_time_above"), stats.time_above, "s");
  max_thread_force = std::max(max_thread_force, stats.peak);
  return path;
}

}  // namespace

MetricSet compute_metrics(const AttemptTrace& trace, const MetricOptions& options, const AttemptTrace* expert) {
  MetricSet set;
  const TaskInterval interval = task_interval(trace, options);
  const double time = interval.end - interval.start;
  set.set("time", time, "s");

  double paths[2] = {0.0, 0.0};
  bool present[2] = {false, false};
  double max_thread_force = 0.0;
  for (int side = 0; side < 2; ++side) {
    const InstrumentTrack& track = trace.instruments[side];
    if (track.time.empty()) continue;
    present[side] = true;
    paths[side] = add_instrument_metrics(set, side, track, interval, options, max_thread_force);
    const double grasps = static_cast<double>(std::count_if(trace.events.begin(), trace.events.end(), [&](const Event& e) {
      return e.kind == EventKind::grasp && e.instrument == side && e.time >= interval.start && e.time <= interval.end;
    }));
    set.set(prefixed(side, "grasps"), grasps, "count");
  }
  add_error_metrics(set, trace, interval, options);  // grasp bookkeeping, collisions, needle angles
  set.set("total.path_length", (paths[0] + paths[1]) * kMm, "mm");
  if (present[0] && present[1]) {
    set.set("ratio.path_length", ratio(paths[0], paths[1]), "ratio");
    set.set("ratio.movements", ratio(*set.value("left.movements"), *set.value("right.movements")), "ratio");
    set.set("ratio.idle_time", ratio(*set.value("left.idle_time"), *set.value("right.idle_time")), "ratio");
  }
  if (expert) add_economy_metrics(set, compute_metrics(*expert, options, nullptr));

  // Thread: the grasp pull is the tension the thread carries at the jaws.
  set.set("thread.max_tension", max_thread_force, "N");
  const bool over_load = std::isfinite(trace.thread_breaking_load) && max_thread_force > trace.thread_breaking_load;
  set.set("thread.breakage", (over_load || has_event(trace, EventKind::thread_breakage)) ? 1.0 : 0.0, "flag");

  // Tissue.
  {
    const Window w = window_of(trace.tissue.time, interval);
    const auto t = slice(trace.tissue.time, w);
    const ForceStats stats = force_stats(t, magnitudes(slice(trace.tissue.force, w)), options.tissue_force_threshold);
    set.set("tissue.force_peak", stats.peak, "N");
    set.set("tissue.force_rms", stats.rms, "N");
    set.set("tissue.force_impulse", stats.impulse, "N s");
    set.set("tissue.force_time_above", stats.time_above, "s");
    set.set("tissue.avulsion", has_event(trace, EventKind::avulsion) ? 1.0 : 0.0, "flag");
  }

  // Accuracy.
  const std::vector<double> errors = puncture_errors(trace.puncture_positions, trace.target_marks);
  set.set("puncture.count", static_cast<double>(trace.puncture_positions.size()), "count");
  if (!errors.empty()) {
    const double total = std::accumulate(errors.begin(), errors.end(), 0.0);
    set.set("puncture.error_max", *std::max_element(errors.begin(), errors.end()) * kMm, "mm");
    set.set("puncture.error_mean", total / static_cast<double>(errors.size()) * kMm, "mm");
    set.set("puncture.error_total", total * kMm, "mm");
  }
  if (std::isfinite(trace.slit_gap)) set.set("slit_gap", trace.slit_gap * kMm, "mm");

  // Knot.
  set.set("knot.tied", trace.knot_type == KnotType::kUnknot ? 0.0 : 1.0, "flag");
  set.set("knot.throws", static_cast<double>(trace.throws.size()), "count");
  if (options.required_knot)
    set.set("knot.type_correct", trace.knot_type == *options.required_knot ? 1.0 : 0.0, "flag");
  if (std::isfinite(trace.knot_slip)) set.set("knot.slip", trace.knot_slip * kMm, "mm");
  if (std::isfinite(trace.knot_slip) || trace.knot_untied_under_load) {
    const bool secure = !trace.knot_untied_under_load && trace.knot_type != KnotType::kUnknot &&
                        trace.knot_slip <= options.knot_slip_tolerance;
    set.set("knot.secure", secure ? 1.0 : 0.0, "flag");
    set.set("knot.insecure", secure ? 0.0 : 1.0, "flag");  // for rubrics: a penalty weight per slip
  }

  set.set("device.faults",
          static_cast<double>(std::count_if(trace.events.begin(), trace.events.end(),
                                            [](const Event& e) { return e.kind == EventKind::fault; })),
          "count");
  return set;
}

void add_economy_metrics(MetricSet& trainee, const MetricSet& expert) {
  auto economy = [&](const char* name) {
    const auto mine = trainee.value(name), reference = expert.value(name);
    return mine && reference ? ratio(*mine, *reference) : kNaN;
  };
  trainee.set("economy.path_length", economy("total.path_length"), "ratio");
  trainee.set("economy.time", economy("time"), "ratio");
}

const std::vector<MetricInfo>& metric_catalog() {
  static const std::vector<MetricInfo> catalog = {
      {"time", "s", "task end minus task start"},
      {"<side>.path_length", "mm", "tip path length over the task"},
      {"<side>.roll_path", "rad", "sum of absolute roll changes"},
      {"<side>.direction_path", "rad", "sum of angles between successive trocar directions"},
      {"<side>.depth_travel", "mm", "sum of absolute insertion depth changes"},
      {"<side>.movements", "count", "speed peaks above the movement threshold, minimum separation apart"},
      {"<side>.idle_time", "s", "time with smoothed speed below the idle threshold"},
      {"<side>.tremor", "mm", "RMS of the tip motion between position_lowpass_hz and tremor_band_hz"},
      {"<side>.mean_speed", "mm/s", "path length over the task duration"},
      {"<side>.peak_speed", "mm/s", "largest smoothed tip speed"},
      {"<side>.speed_peaks_over_<T>_mm_s", "count", "speed peaks above T mm/s"},
      {"<side>.sparc", "", "spectral arc length of the smoothed speed"},
      {"<side>.ldlj", "", "log dimensionless jerk of the smoothed speed"},
      {"<side>.sparc_per_movement", "", "mean SPARC over the movements"},
      {"<side>.ldlj_per_movement", "", "mean LDLJ over the movements"},
      {"<side>.grasps", "count", "grasp events of this instrument"},
      {"<side>.holds_needle_at_end", "flag", "this instrument holds the needle at the task end"},
      {"needle.transfers", "count", "hand-offs of the needle from one instrument straight to the other"},
      {"needle.drops", "count", "releases of the needle that leave it in neither instrument"},
      {"<side>.missed_grasps", "count", "jaw closures within 5 mm of the thread or needle that grasped nothing"},
      {"<side>.regrasps", "count", "grasps of what this instrument let go of at most regrasp_window_s before"},
      {"thread.drops", "count", "thread releases that leave neither thread nor needle in any instrument"},
      {"thread.hand_changes", "count", "the thread held by one instrument alone, then by the other alone, not let go between"},
      {"instruments.collisions", "count", "episodes of the two instruments' shafts or jaws touching (hysteresis)"},
      {"instruments.closest_gap", "mm", "smallest surface gap between the two instruments (negative: overlap)"},
      {"<side>.thread_force_peak", "N", "peak force on the thread at this grasp"},
      {"<side>.thread_force_rms", "N", "RMS force while grasping"},
      {"<side>.thread_force_impulse", "N s", "integral of |F| dt while grasping"},
      {"<side>.thread_force_time_above", "s", "time with |F| above the thread force threshold"},
      {"total.path_length", "mm", "left plus right path length"},
      {"ratio.path_length", "ratio", "left over right path length"},
      {"ratio.movements", "ratio", "left over right movements"},
      {"ratio.idle_time", "ratio", "left over right idle time"},
      {"economy.path_length", "ratio", "total path length over the expert's"},
      {"economy.time", "ratio", "time over the expert's"},
      {"thread.max_tension", "N", "largest grasp force on the thread"},
      {"thread.breakage", "flag", "breakage event or tension above the breaking load"},
      {"tissue.force_peak", "N", "peak force on the tissue"},
      {"tissue.force_rms", "N", "RMS tissue force over the task"},
      {"tissue.force_impulse", "N s", "integral of tissue |F| dt"},
      {"tissue.force_time_above", "s", "time with tissue |F| above its threshold"},
      {"tissue.avulsion", "flag", "the tissue was torn off its base"},
      {"tissue.excess_force_episodes", "count", "episodes of tissue |F| above its threshold, ending below tissue_force_release"},
      {"puncture.count", "count", "needle punctures"},
      {"puncture.error_max", "mm", "largest puncture distance from its nearest mark"},
      {"puncture.error_mean", "mm", "mean puncture distance from the nearest mark"},
      {"puncture.error_total", "mm", "sum of puncture distances from the nearest marks"},
      {"puncture.entry_angle_mean", "deg", "mean angle of the needle from perpendicular to the surface at entry"},
      {"puncture.entry_angle_max", "deg", "largest angle of the needle from perpendicular at entry"},
      {"puncture.exit_angle_mean", "deg", "mean angle of the needle from perpendicular to the surface at exit"},
      {"puncture.exit_angle_max", "deg", "largest angle of the needle from perpendicular at exit"},
      {"slit_gap", "mm", "gap left in the slit after tying"},
      {"knot.tied", "flag", "a knot was recognised"},
      {"knot.throws", "count", "throws in the tied knot"},
      {"knot.type_correct", "flag", "the tied knot is the required type"},
      {"knot.slip", "mm", "slip under the security pull"},
      {"knot.secure", "flag", "the knot held with slip within tolerance"},
      {"knot.insecure", "flag", "1 - knot.secure (a rubric penalty weight applies per insecure knot)"},
      {"device.faults", "count", "device fault events"},
  };
  return catalog;
}

bool is_known_metric(std::string_view name) {
  std::string_view generic = name;
  std::string with_side;
  for (const char* side : kSides) {
    const std::string prefix = std::string(side) + ".";
    if (name.starts_with(prefix)) {
      with_side = "<side>." + std::string(name.substr(prefix.size()));
      generic = with_side;
      break;
    }
  }
  for (const MetricInfo& info : metric_catalog()) {
    if (info.name == generic) return true;
  }
  // <side>.speed_peaks_over_<digits>_mm_s
  constexpr std::string_view head = "<side>.speed_peaks_over_", tail = "_mm_s";
  if (generic.starts_with(head) && generic.ends_with(tail) && generic.size() > head.size() + tail.size()) {
    const std::string_view digits = generic.substr(head.size(), generic.size() - head.size() - tail.size());
    return std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; });
  }
  return false;
}

}  // namespace lapknot::assess
