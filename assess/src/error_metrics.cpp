// Error counts. Grasp bookkeeping walks the events an instant at a time: a hand-off reports the
// taker's grasp and the giver's release at the same time stamp, in instrument order, so what
// held before an instant and after it is compared, never the events one by one.
#include "lapknot/assess/error_metrics.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "lapknot/assess/force_metrics.hpp"
#include "lapknot/assess/motion_metrics.hpp"
#include "lapknot/physics/forces.hpp"

namespace lapknot::assess {
namespace {

constexpr double kMmPerM = 1000.0;
constexpr double kNoValue = std::numeric_limits<double>::quiet_NaN();

double vec_dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double vec_norm(const Vec3& a) { return std::sqrt(vec_dot(a, a)); }

// Calls visit(time, first, last) for each run [first, last) of events sharing one time stamp.
template <typename Visit>
void for_each_instant(const std::vector<Event>& events, Visit&& visit) {
  for (std::size_t k = 0; k < events.size();) {
    std::size_t last = k;
    while (last < events.size() && events[last].time == events[k].time) ++last;
    visit(events[k].time, k, last);
    k = last;
  }
}

bool within(const TaskInterval& interval, double time) { return time >= interval.start && time <= interval.end; }

}  // namespace

NeedleHandling needle_handling(const AttemptTrace& trace, const TaskInterval& interval) {
  NeedleHandling out;
  int holder = -1;
  for_each_instant(trace.events, [&](double time, std::size_t first, std::size_t last) {
    const int before = holder;
    for (std::size_t k = first; k < last; ++k) {
      const Event& e = trace.events[k];
      if (e.object != GraspedObject::needle) continue;
      out.seen = true;
      if (e.kind == EventKind::grasp) holder = e.instrument;
      if (e.kind == EventKind::release && holder == e.instrument) holder = -1;
    }
    if (time > interval.end) return;  // the holder at the end is the one before this instant
    out.holder_at_end = holder;
    if (time < interval.start) return;
    if (before >= 0 && holder >= 0 && holder != before) ++out.transfers;
    if (before >= 0 && holder < 0) ++out.drops;
  });
  return out;
}

ThreadHandling thread_handling(const AttemptTrace& trace, const TaskInterval& interval) {
  ThreadHandling out;
  bool thread[2] = {false, false}, needle[2] = {false, false};
  int last_alone = -1;  // the instrument that last held the thread alone, since it was last let go
  std::vector<double> drops;  // instants in the task the thread fell free
  double last_grasp = -std::numeric_limits<double>::infinity();  // in the task
  for_each_instant(trace.events, [&](double time, std::size_t first, std::size_t last) {
    const bool held_before = thread[0] || thread[1];
    for (std::size_t k = first; k < last; ++k) {
      const Event& e = trace.events[k];
      if (e.instrument < 0 || e.instrument > 1 || (e.kind != EventKind::grasp && e.kind != EventKind::release)) continue;
      bool* held = e.object == GraspedObject::needle ? needle : e.object == GraspedObject::thread ? thread : nullptr;
      if (held) held[e.instrument] = e.kind == EventKind::grasp;
      if (held && e.kind == EventKind::grasp && within(interval, time)) last_grasp = time;
    }
    const bool counted = within(interval, time);
    const bool anything = thread[0] || thread[1] || needle[0] || needle[1];
    if (held_before && !anything && counted) drops.push_back(time);
    if (!thread[0] && !thread[1]) {
      last_alone = -1;
      return;
    }
    const int alone = thread[0] != thread[1] ? (thread[0] ? 0 : 1) : -1;
    if (alone < 0) return;  // both hold it: a hand-off under way
    if (last_alone >= 0 && alone != last_alone && counted) ++out.hand_changes;
    last_alone = alone;
  });
  // The thread put down for good (nothing taken up after it in the task) is the exercise ending,
  // not a drop.
  out.drops = static_cast<int>(std::count_if(drops.begin(), drops.end(), [&](double t) { return t < last_grasp; }));
  return out;
}

int regrasps(const AttemptTrace& trace, int instrument, const TaskInterval& interval, double window_s) {
  int count = 0;
  double released_at[3] = {-1.0, -1.0, -1.0};  // by GraspedObject, -1: not released yet
  bool released[3] = {false, false, false};
  for (const Event& e : trace.events) {
    if (e.instrument != instrument) continue;
    const int object = static_cast<int>(e.object);
    if (e.kind == EventKind::release) {
      released[object] = true;
      released_at[object] = e.time;
    } else if (e.kind == EventKind::grasp) {
      if (released[object] && e.time - released_at[object] <= window_s && within(interval, e.time)) ++count;
      released[object] = false;
    }
  }
  return count;
}

std::vector<JawClosure> jaw_closures(const InstrumentTrack& track, double close_below, double open_above) {
  std::vector<JawClosure> out;
  const std::size_t n = std::min(track.time.size(), track.jaw_opening.size());
  if (n == 0) return out;
  // Jaws that start closed are holding or at rest, not closing.
  bool armed = track.jaw_opening[0] >= close_below;
  for (std::size_t k = 1; k < n; ++k) {
    const double jaw = track.jaw_opening[k];
    if (armed && jaw < close_below) {
      out.push_back({k, track.time[k - 1], std::numeric_limits<double>::infinity()});
      armed = false;
    } else if (!armed && jaw > open_above) {
      armed = true;
      if (!out.empty() && std::isinf(out.back().to)) out.back().to = track.time[k];
    }
  }
  return out;
}

double missed_grasps(const AttemptTrace& trace, int instrument, const TaskInterval& interval, const MetricOptions& options) {
  const InstrumentTrack& track = trace.instruments[instrument];
  if (track.object_distance.size() != track.size() || track.size() == 0) return kNoValue;
  if (std::none_of(track.object_distance.begin(), track.object_distance.end(), [](double d) { return std::isfinite(d); })) {
    return kNoValue;
  }
  int missed = 0;
  for (const JawClosure& c : jaw_closures(track, options.grasp_close_below, options.grasp_open_above)) {
    // From the first sample, not the task start: the task starts at the first grasp, and the
    // misses before it are the first errors a trainee makes.
    if (track.time[c.sample] > interval.end) break;
    if (c.sample > 0 && track.grasping[c.sample - 1]) continue;  // already holding something
    const double distance = track.object_distance[c.sample];
    if (!std::isfinite(distance)) return kNoValue;
    if (distance > options.missed_grasp_distance) continue;
    const bool took = std::any_of(trace.events.begin(), trace.events.end(), [&](const Event& e) {
      return e.kind == EventKind::grasp && e.instrument == instrument && e.time >= c.from && e.time <= c.to;
    });
    missed += !took;
  }
  return missed;
}

int episodes_above(std::span<const double> values, double enter_above, double leave_below) {
  int episodes = 0;
  bool inside = false;
  for (double v : values) {
    if (!inside && v > enter_above) {
      inside = true;
      ++episodes;
    } else if (inside && v < leave_below) {
      inside = false;
    }
  }
  return episodes;
}

double instrument_gap(const physics::Instrument& a, const physics::Instrument& b) {
  struct Capsule {
    physics::Segment axis;
    double radius;
  };
  const auto capsules = [](const physics::Instrument& instrument) {
    const physics::InstrumentGeometry& g = instrument.geometry();
    const physics::Vec3 tip = instrument.tip();
    const double inside = std::min(g.shaft_length, instrument.pose().depth);  // the shaft within the body
    return std::array<Capsule, 3>{Capsule{{tip - inside * instrument.direction(), tip}, g.shaft_radius},
                                  Capsule{instrument.jaw(0), g.jaw_radius}, Capsule{instrument.jaw(1), g.jaw_radius}};
  };
  double gap = std::numeric_limits<double>::infinity();
  for (const Capsule& p : capsules(a)) {
    for (const Capsule& q : capsules(b)) {
      gap = std::min(gap, physics::forces::closest_points(p.axis.a, p.axis.b, q.axis.a, q.axis.b).distance - p.radius - q.radius);
    }
  }
  return gap;
}

CollisionStats instrument_collisions(const AttemptTrace& trace, const TaskInterval& interval, const MetricOptions& options) {
  CollisionStats out;
  const InstrumentGapTrack& track = trace.instrument_gap;
  if (track.size() == 0 || track.gap.size() != track.size()) return out;
  const auto lo = std::lower_bound(track.time.begin(), track.time.end(), interval.start);
  const auto hi = std::upper_bound(lo, track.time.end(), interval.end);
  // Minus the gap, so that an episode is "above": it begins above -contact and ends below -release.
  std::vector<double> closeness;
  for (auto it = lo; it != hi; ++it) closeness.push_back(-track.gap[static_cast<std::size_t>(it - track.time.begin())]);
  out.episodes = episodes_above(closeness, -options.collision_contact_gap, -options.collision_release_gap);
  if (!closeness.empty()) out.closest_gap = -*std::max_element(closeness.begin(), closeness.end());
  return out;
}

double needle_angle_from_perpendicular_deg(const PunctureGeometry& puncture) {
  const double n = vec_norm(puncture.normal), d = vec_norm(puncture.needle_direction);
  if (!(n > 0.0) || !(d > 0.0)) return kNoValue;
  const double cosine = std::min(1.0, std::abs(vec_dot(puncture.normal, puncture.needle_direction)) / (n * d));
  return std::acos(cosine) * 180.0 / std::numbers::pi;
}

void add_error_metrics(MetricSet& set, const AttemptTrace& trace, const TaskInterval& interval, const MetricOptions& options) {
  constexpr const char* kSides[2] = {"left", "right"};
  for (int side = 0; side < 2; ++side) {
    if (trace.instruments[side].size() == 0) continue;
    const std::string prefix = std::string(kSides[side]) + ".";
    set.set(prefix + "missed_grasps", missed_grasps(trace, side, interval, options), "count");
    set.set(prefix + "regrasps", regrasps(trace, side, interval, options.regrasp_window_s), "count");
  }
  if (const NeedleHandling needle = needle_handling(trace, interval); needle.seen) {
    set.set("needle.transfers", needle.transfers, "count");
    set.set("needle.drops", needle.drops, "count");
    for (int side = 0; side < 2; ++side) {
      set.set(std::string(kSides[side]) + ".holds_needle_at_end", needle.holder_at_end == side ? 1.0 : 0.0, "flag");
    }
  }
  const ThreadHandling thread = thread_handling(trace, interval);
  set.set("thread.drops", thread.drops, "count");
  set.set("thread.hand_changes", thread.hand_changes, "count");

  const CollisionStats collisions = instrument_collisions(trace, interval, options);
  set.set("instruments.collisions", collisions.episodes, "count");
  set.set("instruments.closest_gap", collisions.closest_gap * kMmPerM, "mm");

  // Tissue force episodes over the task window, beside tissue.force_time_above.
  {
    const auto lo = std::lower_bound(trace.tissue.time.begin(), trace.tissue.time.end(), interval.start);
    const auto hi = std::upper_bound(lo, trace.tissue.time.end(), interval.end);
    const auto begin = static_cast<std::size_t>(lo - trace.tissue.time.begin());
    const auto end = std::min(static_cast<std::size_t>(hi - trace.tissue.time.begin()), trace.tissue.force.size());
    const std::size_t first = std::min(begin, end);
    const std::span<const double> time(trace.tissue.time.data() + first, end - first);
    // Smoothed as the pad judges avulsion (over 20 ms): single-tick contact spikes are no episodes.
    const std::vector<double> force = moving_average(
        magnitudes(std::span<const Vec3>(trace.tissue.force).subspan(first, end - first)), time, options.tissue_force_smoothing_s);
    set.set("tissue.excess_force_episodes",
            episodes_above(force, options.tissue_force_threshold, options.tissue_force_release), "count");
  }

  // Needle angles, per kind of puncture; absent when the attempt made none of that kind.
  for (const bool entry : {true, false}) {
    double sum = 0.0, worst = 0.0;
    int count = 0;
    for (const PunctureGeometry& p : trace.puncture_geometry) {
      if (p.entry != entry) continue;
      const double angle = needle_angle_from_perpendicular_deg(p);
      if (!std::isfinite(angle)) continue;
      sum += angle, worst = std::max(worst, angle), ++count;
    }
    if (count == 0) continue;
    const std::string prefix = entry ? "puncture.entry_angle_" : "puncture.exit_angle_";
    set.set(prefix + "mean", sum / count, "deg");
    set.set(prefix + "max", worst, "deg");
  }
}

}  // namespace lapknot::assess
