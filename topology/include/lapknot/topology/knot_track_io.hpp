#pragma once
// JSON out for the crossing tracker (`lapknot knot track`): the throw events of an attempt, each
// with its time, the Gauss code at that moment, the crossings that were tight and the throw.
#include <string>
#include <vector>

#include "lapknot/topology/knot_io.hpp"
#include "lapknot/topology/knot_sequence.hpp"

namespace lapknot::topology {

// {"time", "event", "throw": {"index", "wraps", "sense", "factor", "instrument", "laid_down_at"},
//  "knot", "gauss", "tight_crossings"} per event, in time order.
std::string throw_events_json(const std::vector<ThrowEvent>& events, int indent = 2);

// Runs a CrossingTracker and a ThrowSequence over the frames (with their contact pairs) and
// prints {"frames", "direction", "events": [...], "final": {"knot", "gauss", "crossings",
// "tight_crossings"}, "tracker": {"evaluations", "broad_phase_builds"}}. A frame the tracker
// cannot read is a lapknot::InputError naming `source` and frames[i].points[j].
std::string knot_track_json(const std::vector<ThreadFrame>& frames, const std::string& source, int indent = 2);

}  // namespace lapknot::topology
