#include "lapknot/assess/trace.hpp"

#include <gtest/gtest.h>

namespace lapknot::assess {
namespace {

InstrumentTrack track(int n) {
  InstrumentTrack t;
  for (int i = 0; i < n; ++i) {
    t.time.push_back(i * 0.001);
    t.tip_position.push_back({0, 0, 0});
    t.trocar_direction.push_back({0, 0, 1});
    t.insertion_depth.push_back(0.1);
    t.roll.push_back(0);
    t.jaw_opening.push_back(0);
    t.thread_force.push_back({0, 0, 0});
    t.grasping.push_back(0);
  }
  return t;
}

TEST(ValidateTrace, ConsistentTraceHasNoProblems) {
  AttemptTrace trace;
  trace.instruments = {track(10), track(12)};
  EXPECT_TRUE(validate_trace(trace).empty());
}

TEST(ValidateTrace, ReportsShapeAndOrderProblems) {
  AttemptTrace trace;
  trace.instruments = {track(10), track(10)};
  trace.instruments[0].roll.pop_back();
  trace.instruments[1].time[5] = trace.instruments[1].time[4];
  trace.tissue.time = {0.0, 1.0};
  trace.events = {{2.0, EventKind::grasp, 0, {}, ""}, {1.0, EventKind::release, 3, {}, ""}};
  const auto problems = validate_trace(trace);
  ASSERT_EQ(problems.size(), 5u);
  EXPECT_EQ(problems[0], "left.roll has 9 samples, time has 10");
  EXPECT_EQ(problems[1], "right.time is not strictly increasing at sample 5");
  EXPECT_EQ(problems[2], "tissue.force has 0 samples, time has 2");
  EXPECT_EQ(problems[3], "events are not in time order at event 1");
  EXPECT_EQ(problems[4], "events[1].instrument must be -1, 0 or 1");
}

TEST(EventKind, NamesAreStable) {
  EXPECT_STREQ(to_string(EventKind::knot_complete), "knot_complete");
  EXPECT_STREQ(to_string(EventKind::thread_breakage), "thread_breakage");
}

}  // namespace
}  // namespace lapknot::assess
