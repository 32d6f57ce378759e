// The error counts (issue 22.3) against hand-made traces whose answers are known by construction:
// event sequences for the grasp bookkeeping, jaw and distance profiles for missed grasps, two
// instruments moved past each other for collisions, needles at set angles for the punctures.
// Each edge case is on its boundary: a grasp exactly a window after its release, a force exactly
// at its threshold, instruments exactly touching, a jaw wobbling inside its hysteresis band.
#include "lapknot/assess/error_metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

namespace lapknot::assess {
namespace {

Event grasp_event(double time, EventKind kind, int instrument, GraspedObject object) {
  Event e{time, kind, instrument, {}, ""};
  e.object = object;
  return e;
}
Event thread_grasp(double time, int instrument) { return grasp_event(time, EventKind::grasp, instrument, GraspedObject::thread); }
Event thread_release(double time, int instrument) { return grasp_event(time, EventKind::release, instrument, GraspedObject::thread); }
Event needle_grasp(double time, int instrument) { return grasp_event(time, EventKind::grasp, instrument, GraspedObject::needle); }
Event needle_release(double time, int instrument) { return grasp_event(time, EventKind::release, instrument, GraspedObject::needle); }
Event knot_done(double time) { return {time, EventKind::knot_complete, -1, {}, "square"}; }

// Both instruments still at 1 kHz for `seconds`, jaws open, far from everything.
AttemptTrace still_trace(double seconds) {
  AttemptTrace trace;
  for (int side = 0; side < 2; ++side) {
    const int n = static_cast<int>(std::lround(seconds * 1000));
    for (int i = 0; i <= n; ++i) {
      InstrumentSample s;
      s.time = i * 1e-3;
      s.tip_position = {side == 0 ? -0.05 : 0.05, 0.0, 0.0};
      s.trocar_direction = {0.0, 0.0, -1.0};
      s.insertion_depth = 0.1;
      s.jaw_opening = 1.0;
      s.object_distance = 0.05;
      trace.instruments[side].push_back(s);
    }
  }
  return trace;
}

TEST(Regrasps, AGraspExactlyAWindowAfterItsReleaseCountsAndOneJustLaterDoesNot) {
  AttemptTrace trace = still_trace(10);
  trace.events = {thread_grasp(0.5, 0),
                  thread_release(1.0, 0), thread_grasp(2.0, 0),              // 1.0 s later: the window's edge
                  thread_release(3.0, 0), thread_grasp(4.0009765625, 0),     // 2^-10 s past it
                  needle_release(5.0, 1), needle_grasp(5.25, 1),             // the right, its own object
                  thread_release(6.0, 1), needle_grasp(6.5, 1),              // another object: no re-grasp
                  thread_release(7.0, 0), thread_grasp(7.5, 1),              // the other hand took it
                  knot_done(8.0), thread_release(8.2, 0), thread_grasp(8.4, 0)};  // after the task
  const TaskInterval interval = task_interval(trace, {});
  ASSERT_DOUBLE_EQ(interval.start, 0.5);
  EXPECT_EQ(regrasps(trace, 0, interval, 1.0), 1);
  EXPECT_EQ(regrasps(trace, 1, interval, 1.0), 1);
  EXPECT_EQ(regrasps(trace, 0, interval, 1.0009765625), 2);  // the window widened to the late one
  const MetricSet m = compute_metrics(trace, {});
  EXPECT_EQ(*m.value("left.regrasps"), 1.0);
  EXPECT_EQ(*m.value("right.regrasps"), 1.0);
  EXPECT_EQ(m.find("left.regrasps")->unit, "count");
}

TEST(ThreadHandling, DropsAndHandChangesFollowWhatEachHandHolds) {
  AttemptTrace trace = still_trace(10);
  trace.events = {thread_grasp(1.0, 0),
                  thread_grasp(2.0, 1), thread_release(2.5, 0),        // left -> right through both: a change
                  thread_release(3.0, 1),                              // in neither hand: a drop
                  thread_grasp(4.0, 0),                                // taken again: no change (it was let go)
                  thread_release(5.0, 0), thread_grasp(5.0, 1),        // one instant, giver first: a change
                  needle_grasp(6.0, 1), thread_release(6.5, 1),        // the needle on the thread still held
                  needle_release(7.0, 1),                              // a needle drop, not a thread drop
                  knot_done(8.0),
                  thread_grasp(9.0, 0), thread_release(9.5, 0)};       // after the task: not counted
  const TaskInterval interval = task_interval(trace, {});
  const ThreadHandling thread = thread_handling(trace, interval);
  EXPECT_EQ(thread.drops, 1);
  EXPECT_EQ(thread.hand_changes, 2);
  const MetricSet m = compute_metrics(trace, {});
  EXPECT_EQ(*m.value("thread.drops"), 1.0);
  EXPECT_EQ(*m.value("thread.hand_changes"), 2.0);
  EXPECT_EQ(*m.value("needle.drops"), 1.0);  // the needle's own count, reused
  EXPECT_EQ(*m.value("needle.transfers"), 0.0);
}

TEST(ThreadHandling, TheThreadPutDownForGoodAtTheEndIsNoDrop) {
  AttemptTrace trace = still_trace(5);
  // No knot: the task ends at the last event, the final release. Dropped at 2 s and taken up
  // again at 3 s: one drop; let go at 4 s with nothing taken up after: the exercise's end.
  trace.events = {thread_grasp(1.0, 0), thread_release(2.0, 0), thread_grasp(3.0, 0), thread_release(4.0, 0)};
  EXPECT_EQ(thread_handling(trace, task_interval(trace, {})).drops, 1);
  trace.events.push_back(needle_grasp(4.5, 1));  // something taken up after it: 4 s was a drop too
  EXPECT_EQ(thread_handling(trace, task_interval(trace, {})).drops, 2);
}

TEST(ThreadHandling, AHandOffReportedTakerFirstIsAChangeAndNoDrop) {
  AttemptTrace trace = still_trace(4);
  trace.events = {thread_grasp(1.0, 1), thread_grasp(2.0, 0), thread_release(2.0, 1), knot_done(3.0)};
  const ThreadHandling thread = thread_handling(trace, task_interval(trace, {}));
  EXPECT_EQ(thread.drops, 0);
  EXPECT_EQ(thread.hand_changes, 1);
}

// Left jaws closing at `at` (0.5 s down to 0.1), holding at `close_to` until `reopen`, open after.
void close_jaws(InstrumentTrack& track, double at, double reopen, double distance, double close_to = 0.1) {
  for (std::size_t k = 0; k < track.size(); ++k) {
    if (track.time[k] >= at && track.time[k] < reopen) {
      track.jaw_opening[k] = close_to;
      track.object_distance[k] = distance;
    }
  }
}

TEST(MissedGrasps, ClosuresNearTheThreadThatTookNothingCountFromTheFirstSampleToTheTaskEnd) {
  AttemptTrace trace = still_trace(6);
  InstrumentTrack& left = trace.instruments[0];
  close_jaws(left, 0.5, 1.0, 0.003);    // A: near, before the first grasp, took nothing: missed
  close_jaws(left, 1.5, 1.8, 0.010);    // B: 10 mm away: a closure, not a grasp attempt
  close_jaws(left, 2.0, 3.0, 0.001);    // C: took the thread
  close_jaws(left, 3.5, 4.0, 0.005);    // D: exactly 5 mm: near, took nothing: missed
  // ...its jaws wobbling up to 0.3 and back (inside the 0.2-0.35 band) is still the same closure.
  for (std::size_t k = 0; k < left.size(); ++k) {
    if (left.time[k] >= 3.6 && left.time[k] < 3.7) left.jaw_opening[k] = 0.3;
  }
  close_jaws(left, 4.5, 5.0, 0.001);    // E: after the knot: outside the task
  for (std::size_t k = 0; k < left.size(); ++k) left.grasping[k] = left.time[k] >= 2.0 && left.time[k] < 3.0;
  trace.events = {thread_grasp(2.0, 0), thread_release(3.0, 0), knot_done(4.2)};
  const TaskInterval interval = task_interval(trace, {});
  ASSERT_DOUBLE_EQ(interval.start, 2.0);
  EXPECT_EQ(jaw_closures(left, 0.2, 0.35).size(), 5u);
  EXPECT_EQ(missed_grasps(trace, 0, interval, {}), 2.0);
  EXPECT_EQ(missed_grasps(trace, 1, interval, {}), 0.0);  // the right never closed
  MetricOptions tighter;
  tighter.missed_grasp_distance = 0.004;  // D is then too far to be an attempt
  EXPECT_EQ(missed_grasps(trace, 0, interval, tighter), 1.0);
  // A grasp the environment forms a tick after the jaws crossed the threshold belongs to its closure.
  trace.events[0].time = 2.001;
  EXPECT_EQ(missed_grasps(trace, 0, interval, {}), 2.0);
}

TEST(MissedGrasps, ATraceWithoutTheDistanceHasThemNotMeasuredWrittenAsNull) {
  AttemptTrace trace = still_trace(2);
  for (InstrumentTrack& t : trace.instruments) t.object_distance.clear();
  EXPECT_TRUE(validate_trace(trace).empty());
  const MetricSet m = compute_metrics(trace, {});
  ASSERT_NE(m.find("left.missed_grasps"), nullptr);
  EXPECT_TRUE(std::isnan(*m.value("left.missed_grasps")));
  const auto json = nlohmann::json::parse(m.to_json_text());
  bool seen = false;
  for (const auto& item : json) {
    if (item["name"] == "left.missed_grasps") seen = item["value"].is_null();
  }
  EXPECT_TRUE(seen);
  // A distance array of the wrong length is a shape problem.
  trace.instruments[0].object_distance = {0.1};
  EXPECT_FALSE(validate_trace(trace).empty());
}

TEST(Episodes, HysteresisMakesAForceHoveringAtTheThresholdOneEpisode) {
  const std::vector<double> force = {0.0, 3.0, 2.2, 3.0, 1.9, 2.6, 2.5, 2.01, 2.7, 0.0};
  EXPECT_EQ(episodes_above(force, 2.5, 2.0), 2);
  EXPECT_EQ(episodes_above(force, 2.5, 2.5), 4);   // without hysteresis every dip below 2.5 splits one
  EXPECT_EQ(episodes_above(std::vector<double>{2.5, 2.5, 2.5}, 2.5, 2.0), 0);  // at, not above
  EXPECT_EQ(episodes_above(std::vector<double>{3.0, 3.0}, 2.5, 2.0), 1);       // starts above: one
}

TEST(Episodes, TissueExcessForceIsCountedBesideTheTimeAbove) {
  AttemptTrace trace = still_trace(3);
  // 1 N at rest; pushes to 3 N at 0.5 s, dips to 2.2 N (above the 2 N release), 3 N again, then
  // back to rest at 1.5 s; a second push to 2.8 N at 2.0 s.
  for (int i = 0; i <= 3000; ++i) {
    const double t = i * 1e-3;
    double f = 1.0;
    if (t >= 0.5 && t < 1.5) f = t >= 0.9 && t < 1.1 ? 2.2 : 3.0;
    if (t >= 2.0 && t < 2.3) f = 2.8;
    trace.tissue.time.push_back(t);
    trace.tissue.force.push_back({0.0, 0.0, f});
  }
  MetricOptions whole;
  whole.task_start = TaskStart::first_sample;
  whole.task_end = TaskEnd::last_sample;
  const MetricSet m = compute_metrics(trace, whole);
  EXPECT_EQ(*m.value("tissue.excess_force_episodes"), 2.0);
  whole.tissue_force_release = whole.tissue_force_threshold;  // without hysteresis the dip splits one
  EXPECT_EQ(*compute_metrics(trace, whole).value("tissue.excess_force_episodes"), 3.0);
}

TEST(Episodes, TickLongContactSpikesAreSmoothedAwayAsThePadJudgesAvulsion) {
  AttemptTrace trace = still_trace(0.5);
  // 3 N and 1 N on alternate ticks: 250 crossings raw, a mean of 2 N over any 20 ms.
  for (int i = 0; i <= 500; ++i) {
    trace.tissue.time.push_back(i * 1e-3);
    trace.tissue.force.push_back({0.0, 0.0, i % 2 == 0 ? 3.0 : 1.0});
  }
  MetricOptions whole;
  whole.task_start = TaskStart::first_sample;
  whole.task_end = TaskEnd::last_sample;
  EXPECT_EQ(*compute_metrics(trace, whole).value("tissue.excess_force_episodes"), 0.0);
  whole.tissue_force_smoothing_s = 0;
  EXPECT_EQ(*compute_metrics(trace, whole).value("tissue.excess_force_episodes"), 251.0);
}

// A vertical instrument (5 mm shaft, 1 mm jaws of 15 mm), its tip at (x, y, 0), 10 cm below its trocar.
physics::Instrument vertical_instrument(double x, double y, double jaw_opening = 0.0) {
  physics::TrocarPose pose;
  pose.pivot = physics::Vec3(x, y, 0.1);
  pose.direction = physics::Vec3(0, 0, -1);
  pose.depth = 0.1;
  pose.jaw_opening = jaw_opening;
  return physics::Instrument({}, pose);
}

TEST(Collisions, TheGapIsBetweenTheShaftsAndTheJawsAsPosedOpenJawsReachingFurther) {
  // Parallel shafts 12 mm apart: 12 - 2 x 2.5 mm. The closed jaws lie along the axes, 12 - 2 x 1 mm
  // apart: the shafts are nearer.
  EXPECT_NEAR(instrument_gap(vertical_instrument(0, 0), vertical_instrument(0, 0.012)), 7e-3, 1e-15);
  // The left's jaws fully open (30 degrees each, roll 0: in the plane of the shaft and y for a
  // vertical shaft, physics/instrument.hpp), one jaw's end 15 sin(0.52) mm towards the other
  // instrument and 15 cos(0.52) mm below the tip, beside the right's closed jaws: their axes
  // 12 - 7.45 mm apart, less two jaw radii.
  const double reach = 0.015 * std::sin(0.52);
  EXPECT_NEAR(instrument_gap(vertical_instrument(0, 0, 1.0), vertical_instrument(0, 0.012)), 0.012 - reach - 2e-3, 1e-12);
  // The shaft stops at the trocar: a second instrument beside the shaft's line above the trocar
  // is not touched (it is outside the body).
  physics::TrocarPose high;
  high.pivot = physics::Vec3(0.004, -0.05, 0.15);
  high.direction = physics::Vec3(0, 1, 0);
  high.depth = 0.1;
  EXPECT_GT(instrument_gap(vertical_instrument(0, 0), physics::Instrument({}, high)), 0.04);
}

// The left instrument still, the right one moved to the given axis separations (mm) in turn, 100 ms
// at each: the gap track the session would record.
AttemptTrace passing_instruments(const std::vector<double>& separations_mm) {
  AttemptTrace trace = still_trace(0.1 * static_cast<double>(separations_mm.size()) - 1e-3);
  int i = 0;
  for (double separation : separations_mm) {
    for (int k = 0; k < 100; ++k, ++i) {
      trace.instrument_gap.time.push_back(i * 1e-3);
      trace.instrument_gap.gap.push_back(instrument_gap(vertical_instrument(0, 0), vertical_instrument(separation / 1000.0, 0)));
    }
  }
  return trace;
}

TEST(Collisions, EpisodesOfTheInstrumentsTouchingWithHysteresis) {
  // 4.9 mm apart: the 2.5 mm shafts overlap (one); 5.5 mm: 0.5 mm apart, not yet the 1 mm that
  // ends it; 4.5: still the same; 7: parted; exactly 5: touching, not overlapping; 4.99: two.
  const AttemptTrace trace = passing_instruments({10, 4.9, 5.5, 4.5, 7, 5, 4.99, 10});
  EXPECT_TRUE(validate_trace(trace).empty());
  EXPECT_EQ(trace.instrument_gap.gap[500], 0.0);  // exactly touching
  MetricOptions whole;
  whole.task_start = TaskStart::first_sample;
  whole.task_end = TaskEnd::last_sample;
  const TaskInterval interval = task_interval(trace, whole);
  const CollisionStats stats = instrument_collisions(trace, interval, whole);
  EXPECT_EQ(stats.episodes, 2.0);
  EXPECT_NEAR(stats.closest_gap, -0.5e-3, 1e-15);
  const MetricSet m = compute_metrics(trace, whole);
  EXPECT_EQ(*m.value("instruments.collisions"), 2.0);
  EXPECT_NEAR(*m.value("instruments.closest_gap"), -0.5, 1e-12);
  whole.collision_release_gap = 0.0;  // no hysteresis: 5.5 mm parts them, 4.5 mm is another
  EXPECT_EQ(instrument_collisions(trace, interval, whole).episodes, 3.0);
}

TEST(Collisions, WithoutARecordedGapTheyAreNotMeasured) {
  AttemptTrace trace = still_trace(1);
  const MetricSet m = compute_metrics(trace, {});
  ASSERT_NE(m.find("instruments.collisions"), nullptr);
  EXPECT_TRUE(std::isnan(*m.value("instruments.collisions")));
  trace.instrument_gap.time = {0.0, 0.5};
  trace.instrument_gap.gap = {0.01};
  EXPECT_FALSE(validate_trace(trace).empty());
}

TEST(NeedleAngles, EntryAndExitDeviationFromPerpendicularInDegrees) {
  constexpr double kDeg = std::numbers::pi / 180;
  AttemptTrace trace = still_trace(1);
  auto at = [&](double degrees, bool entry, Vec3 normal) {
    // A needle going into the face (against its normal) or out of it, tilted by `degrees`.
    const double sign = entry ? -1.0 : 1.0;
    PunctureGeometry p;
    p.entry = entry;
    p.normal = normal;
    p.needle_direction = {std::sin(degrees * kDeg), 0.0, sign * std::cos(degrees * kDeg) * normal[2] / std::abs(normal[2])};
    return p;
  };
  trace.puncture_geometry = {at(10, true, {0, 0, 1}), at(30, true, {0, 0, 2}), at(40, false, {0, 0, -1})};
  EXPECT_NEAR(needle_angle_from_perpendicular_deg(trace.puncture_geometry[0]), 10.0, 1e-12);
  EXPECT_NEAR(needle_angle_from_perpendicular_deg(trace.puncture_geometry[1]), 30.0, 1e-12);  // normal not unit
  const MetricSet m = compute_metrics(trace, {});
  EXPECT_NEAR(*m.value("puncture.entry_angle_mean"), 20.0, 1e-12);
  EXPECT_NEAR(*m.value("puncture.entry_angle_max"), 30.0, 1e-12);
  EXPECT_NEAR(*m.value("puncture.exit_angle_mean"), 40.0, 1e-12);
  EXPECT_NEAR(*m.value("puncture.exit_angle_max"), 40.0, 1e-12);
  EXPECT_EQ(m.find("puncture.exit_angle_max")->unit, "deg");
  trace.puncture_geometry.clear();  // no punctures: no angles (like puncture.error_*)
  EXPECT_EQ(compute_metrics(trace, {}).find("puncture.entry_angle_mean"), nullptr);
}

TEST(ErrorMetrics, EveryNewMetricIsInTheCatalog) {
  AttemptTrace trace = passing_instruments({10, 4});
  trace.puncture_geometry = {{0.1, true, {0, 0, 1}, {0, 0, -1}}, {0.15, false, {0, 0, 1}, {0, 0, 1}}};
  trace.events = {needle_grasp(0.0, 1), thread_grasp(0.05, 0)};
  const MetricSet m = compute_metrics(trace, {});
  for (const char* name : {"left.missed_grasps", "right.regrasps", "thread.drops", "thread.hand_changes",
                           "instruments.collisions", "instruments.closest_gap", "tissue.excess_force_episodes",
                           "puncture.entry_angle_mean", "puncture.exit_angle_max", "needle.transfers"}) {
    ASSERT_NE(m.find(name), nullptr) << name;
    EXPECT_TRUE(is_known_metric(name)) << name;
  }
  for (const Metric& metric : m.metrics()) EXPECT_TRUE(is_known_metric(metric.name)) << metric.name;
}

}  // namespace
}  // namespace lapknot::assess
