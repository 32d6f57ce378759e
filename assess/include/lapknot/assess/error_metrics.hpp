#pragma once
// Error counts of an attempt (issue 22.3): what an instructor counts by watching, each a pure
// function of the trace. compute_metrics() adds them all through add_error_metrics(); the pieces
// are public so that tests can check each against a hand-made trace.
//
// Grasp bookkeeping (needle transfers and drops, thread drops and hand changes, re-grasps) reads
// the grasp and release events only. Missed grasps read the jaw track and the distance to the
// thread or needle the session recorded beside it; collisions read the instrument poses and the
// scene's instrument radii; needle angles the puncture geometry. A count whose input the trace
// lacks (a trace made before these were recorded, a scene without instrument bodies) is NaN, "not
// measured" (JSON null), never 0.
#include <span>
#include <vector>

#include "lapknot/assess/attempt_metrics.hpp"
#include "lapknot/assess/metric_set.hpp"
#include "lapknot/assess/trace.hpp"
#include "lapknot/physics/instrument.hpp"

namespace lapknot::assess {

// Who holds the needle, followed through the needle's grasp and release events.
struct NeedleHandling {
  int transfers = 0;  // in the task interval
  int drops = 0;      // in the task interval
  int holder_at_end = -1;
  bool seen = false;  // any needle grasp or release at all
};
NeedleHandling needle_handling(const AttemptTrace& trace, const TaskInterval& interval);

// The thread's own grasps (of thread nodes; the needle on the thread counts as holding it for drops).
struct ThreadHandling {
  int drops = 0;         // instants a thread release left neither thread nor needle in any instrument
  int hand_changes = 0;  // the thread held by one instrument alone, then by the other alone, never let go between
};
ThreadHandling thread_handling(const AttemptTrace& trace, const TaskInterval& interval);

// Grasps by `instrument`, in the interval, of the object it released at most window_s before.
int regrasps(const AttemptTrace& trace, int instrument, const TaskInterval& interval, double window_s);

// One jaw closure: sample index where the opening first fell below close_below, and the window a
// grasp it made may carry (from the sample before it to the sample where the jaws opened again).
struct JawClosure {
  std::size_t sample = 0;
  double from = 0.0, to = 0.0;  // s
};
std::vector<JawClosure> jaw_closures(const InstrumentTrack& track, double close_below, double open_above);

// Closures in [first sample, interval.end] within options.missed_grasp_distance of the thread or
// needle that formed no grasp of this instrument. NaN when the track has no object distance.
double missed_grasps(const AttemptTrace& trace, int instrument, const TaskInterval& interval, const MetricOptions& options);

// Episodes of `values` above enter_above that end when a value falls below leave_below
// (leave_below <= enter_above: hysteresis). A series that starts above counts one.
int episodes_above(std::span<const double> values, double enter_above, double leave_below);

// Surface gap (m, negative: overlap) between two instruments' bodies as the physics shapes them:
// each a shaft capsule from its trocar (at most shaft_length back) to its tip, radius shaft_radius,
// and its two jaw capsules (Instrument::jaw, open as posed), radius jaw_radius. The session records
// it every tick into AttemptTrace::instrument_gap.
double instrument_gap(const physics::Instrument& a, const physics::Instrument& b);

struct CollisionStats {
  double episodes = kNotMeasured;      // count
  double closest_gap = kNotMeasured;   // m, smallest surface gap in the interval
};
CollisionStats instrument_collisions(const AttemptTrace& trace, const TaskInterval& interval, const MetricOptions& options);

// Degrees between the needle's direction and the face's normal line: 0 is perpendicular to the surface.
double needle_angle_from_perpendicular_deg(const PunctureGeometry& puncture);

void add_error_metrics(MetricSet& set, const AttemptTrace& trace, const TaskInterval& interval, const MetricOptions& options);

}  // namespace lapknot::assess
