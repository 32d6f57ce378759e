#include "lapknot/assess/trace.hpp"

#include <gtest/gtest.h>

namespace lapknot::assess {
namespace {

InstrumentTrack track(int n) {
  InstrumentTrack t;
  for (int i = 0; i < n; ++i) t.push_back({.time = i * 0.001, .grasping = i % 2 == 0});
  return t;
}

TEST(InstrumentTrack, PushBackFillsEveryArray) {
  const InstrumentTrack t = track(3);
  EXPECT_EQ(t.size(), 3u);
  EXPECT_EQ(t.roll.size(), 3u);
  EXPECT_EQ(t.trocar_direction[2], (Vec3{0.0, 0.0, 1.0}));
  EXPECT_EQ(t.grasping, (std::vector<std::uint8_t>{1, 0, 1}));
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
