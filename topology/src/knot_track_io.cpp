#include "lapknot/topology/knot_track_io.hpp"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "lapknot/common/error.hpp"

namespace lapknot::topology {

namespace {

using nlohmann::json;

json tight_numbers(const CrossingTracker& tracker) {
  json out = json::array();
  for (std::size_t k = 0; k < tracker.crossings().size(); ++k) {
    if (tracker.crossings()[k].tight) out.push_back(k + 1);
  }
  return out;
}

json events_array(const std::vector<ThrowEvent>& events) {
  json list = json::array();
  for (const ThrowEvent& e : events) {
    const TrackedThrow& t = e.state;
    json thrown = {{"index", e.throw_index}, {"wraps", t.wraps}, {"sense", to_string(t.sense)}, {"factor", t.factor}, {"instrument", t.instrument}};
    thrown["laid_down_at"] = t.laid_at >= 0 ? json(t.laid_at) : json(nullptr);
    list.push_back({{"time", e.time},
                    {"event", std::string(throw_event_name(e.kind))},
                    {"throw", thrown},
                    {"knot", to_string(e.knot_type)},
                    {"gauss", e.gauss},
                    {"tight_crossings", e.tight_crossings}});
  }
  return list;
}

}  // namespace

std::string throw_events_json(const std::vector<ThrowEvent>& events, int indent) { return events_array(events).dump(indent); }

std::string knot_track_json(const std::vector<ThreadFrame>& frames, const std::string& source, int indent) {
  CrossingTracker tracker;
  ThrowSequence sequence;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    try {
      tracker.update(frames[i].time, frames[i].points, frames[i].contacts);
    } catch (const InputError& e) {  // name the file and the frame
      const std::string prefix = e.source() + ": " + e.field() + ": ";
      const std::string what = e.what();
      throw InputError(source, "frames[" + std::to_string(i) + "]." + e.field(), what.substr(std::min(prefix.size(), what.size())));
    }
    sequence.observe(tracker);
  }
  sequence.finish(tracker);
  const Eigen::Vector3d& d = tracker.direction();
  json out = {{"frames", frames.size()}, {"direction", {d.x(), d.y(), d.z()}}, {"events", events_array(sequence.events())}};
  out["final"] = {{"knot", to_string(tracker.knot().type)},
                  {"gauss", tracker.gauss_text()},
                  {"crossings", tracker.crossings().size()},
                  {"tight_crossings", tight_numbers(tracker)}};
  out["tracker"] = {{"evaluations", tracker.stats().evaluations}, {"broad_phase_builds", tracker.stats().broad_phase_builds}};
  return out.dump(indent);
}

}  // namespace lapknot::topology
