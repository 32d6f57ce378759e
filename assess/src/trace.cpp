#include "lapknot/assess/trace.hpp"

namespace lapknot::assess {
namespace {

void check_increasing(const std::vector<double>& time, const std::string& name, std::vector<std::string>& problems) {
  for (std::size_t i = 1; i < time.size(); ++i) {
    if (!(time[i] > time[i - 1])) {
      problems.push_back(name + ".time is not strictly increasing at sample " + std::to_string(i));
      return;
    }
  }
}

}  // namespace

void InstrumentTrack::push_back(const InstrumentSample& sample) {
  time.push_back(sample.time);
  tip_position.push_back(sample.tip_position);
  trocar_direction.push_back(sample.trocar_direction);
  insertion_depth.push_back(sample.insertion_depth);
  roll.push_back(sample.roll);
  jaw_opening.push_back(sample.jaw_opening);
  thread_force.push_back(sample.thread_force);
  grasping.push_back(sample.grasping ? 1 : 0);
  object_distance.push_back(sample.object_distance);
}

std::vector<std::string> validate_trace(const AttemptTrace& trace) {
  std::vector<std::string> problems;
  const char* names[2] = {"left", "right"};
  for (int side = 0; side < 2; ++side) {
    const InstrumentTrack& t = trace.instruments[side];
    const std::size_t n = t.time.size();
    auto check = [&](std::size_t size, const char* field) {
      if (size != n)
        problems.push_back(std::string(names[side]) + "." + field + " has " + std::to_string(size) +
                           " samples, time has " + std::to_string(n));
    };
    check(t.tip_position.size(), "tip_position");
    check(t.trocar_direction.size(), "trocar_direction");
    check(t.insertion_depth.size(), "insertion_depth");
    check(t.roll.size(), "roll");
    check(t.jaw_opening.size(), "jaw_opening");
    check(t.thread_force.size(), "thread_force");
    check(t.grasping.size(), "grasping");
    if (!t.object_distance.empty()) check(t.object_distance.size(), "object_distance");  // empty: not recorded
    check_increasing(t.time, names[side], problems);
  }
  if (trace.tissue.force.size() != trace.tissue.time.size())
    problems.push_back("tissue.force has " + std::to_string(trace.tissue.force.size()) + " samples, time has " +
                       std::to_string(trace.tissue.time.size()));
  check_increasing(trace.tissue.time, "tissue", problems);
  if (trace.instrument_gap.gap.size() != trace.instrument_gap.time.size())
    problems.push_back("instrument_gap.gap has " + std::to_string(trace.instrument_gap.gap.size()) + " samples, time has " +
                       std::to_string(trace.instrument_gap.time.size()));
  check_increasing(trace.instrument_gap.time, "instrument_gap", problems);
  for (std::size_t i = 1; i < trace.events.size(); ++i) {
    if (trace.events[i].time < trace.events[i - 1].time) {
      problems.push_back("events are not in time order at event " + std::to_string(i));
      break;
    }
  }
  for (std::size_t i = 0; i < trace.events.size(); ++i) {
    if (trace.events[i].instrument < -1 || trace.events[i].instrument > 1)
      problems.push_back("events[" + std::to_string(i) + "].instrument must be -1, 0 or 1");
  }
  return problems;
}

const char* to_string(EventKind kind) {
  switch (kind) {
    case EventKind::grasp: return "grasp";
    case EventKind::release: return "release";
    case EventKind::puncture: return "puncture";
    case EventKind::avulsion: return "avulsion";
    case EventKind::thread_breakage: return "thread_breakage";
    case EventKind::fault: return "fault";
    case EventKind::knot_complete: return "knot_complete";
  }
  return "unknown";
}

}  // namespace lapknot::assess
