#include "lapknot/assess/attempt_metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace lapknot::assess {
namespace {

// Left tool: circles of radius 20 mm once per 2 s for 10 s at 1 kHz; right tool: still.
// Grasp at 1 s, knot complete at 9 s, so the task window holds exactly 4 circles of the left tool.
AttemptTrace synthetic_attempt() {
  AttemptTrace trace;
  const double r = 0.02;
  for (int side = 0; side < 2; ++side) {
    InstrumentTrack& t = trace.instruments[side];
    for (int i = 0; i <= 10000; ++i) {
      const double time = i * 0.001;
      InstrumentSample sample;
      sample.time = time;
      const double a = 2 * std::numbers::pi * time / 2.0;
      sample.tip_position = side == 0 ? Vec3{r * std::cos(a), r * std::sin(a), 0.1} : Vec3{0.05, 0.0, 0.1};
      sample.insertion_depth = 0.1;
      // Right tool pulls the thread with 2 N during [4 s, 6 s] while grasping.
      sample.grasping = side == 1 && time >= 4.0 && time <= 6.0;
      sample.thread_force = sample.grasping ? Vec3{0.0, 2.0, 0.0} : Vec3{0.0, 0.0, 0.0};
      t.push_back(sample);
    }
  }
  trace.events.push_back({0.5, EventKind::fault, -1, {}, "jitter"});
  trace.events.push_back({1.0, EventKind::grasp, 0, {}, ""});
  trace.events.push_back({4.0, EventKind::grasp, 1, {}, ""});
  trace.events.push_back({9.0, EventKind::knot_complete, -1, {}, ""});
  trace.events.push_back({9.5, EventKind::release, 1, {}, ""});
  trace.knot_type = KnotType::kSquare;
  trace.throws = {{1, ThrowSense::kRight}, {1, ThrowSense::kLeft}};
  trace.knot_slip = 0.0004;
  trace.slit_gap = 0.0015;
  trace.target_marks = {{0.0, 0.0, 0.0}, {0.02, 0.0, 0.0}};
  trace.puncture_positions = {{0.0, 0.001, 0.0}, {0.02, 0.0, 0.0005}};
  return trace;
}

TEST(TaskInterval, RunsFromFirstGraspToKnotComplete) {
  const AttemptTrace trace = synthetic_attempt();
  const TaskInterval interval = task_interval(trace, {});
  EXPECT_DOUBLE_EQ(interval.start, 1.0);
  EXPECT_DOUBLE_EQ(interval.end, 9.0);
  MetricOptions whole;
  whole.task_start = TaskStart::first_sample;
  whole.task_end = TaskEnd::last_sample;
  EXPECT_DOUBLE_EQ(task_interval(trace, whole).end, 10.0);
  EXPECT_DOUBLE_EQ(task_interval(trace, whole).start, 0.0);
  whole.task_end = TaskEnd::last_event;
  EXPECT_DOUBLE_EQ(task_interval(trace, whole).end, 9.5);
}

TEST(TaskInterval, WithoutKnotEndsAtTheLastEvent) {
  AttemptTrace trace = synthetic_attempt();
  trace.events.erase(trace.events.begin() + 3);
  EXPECT_DOUBLE_EQ(task_interval(trace, {}).end, 9.5);
}

TEST(ComputeMetrics, SyntheticAttemptHasItsKnownAnswers) {
  const AttemptTrace trace = synthetic_attempt();
  MetricOptions options;
  options.required_knot = KnotType::kSquare;
  const MetricSet m = compute_metrics(trace, options);
  EXPECT_DOUBLE_EQ(*m.value("time"), 8.0);
  // 4 circles of radius 20 mm as 8000 chords: 8000 * 2 r sin(pi / 2000). The positions are
  // low-pass filtered first (6 Hz, zero phase), which shrinks a 0.5 Hz circle by the filter's gain
  // there, 1 / (1 + w^4) at the pre-warped frequency ratio w, without turning it: the chords shrink
  // alike. The task window is 1 s from either end of the track, where the filter's start-up
  // transient (pole radius 0.974 a sample) has decayed below 1e-10.
  const double w = std::tan(std::numbers::pi * 0.5 / 1000) / std::tan(std::numbers::pi * 6.0 / 1000);
  const double gain = 1.0 / (1.0 + std::pow(w, 4));
  const double chords = 8000 * 2 * 20.0 * std::sin(std::numbers::pi / 2000) * gain;
  EXPECT_NEAR(*m.value("left.path_length"), chords, 1e-6);
  EXPECT_NEAR(*m.value("total.path_length"), chords, 1e-6);
  EXPECT_NEAR(*m.value("left.mean_speed"), chords / 8.0, 1e-6);
  EXPECT_EQ(*m.value("right.path_length"), 0.0);
  EXPECT_NEAR(*m.value("right.idle_time"), 8.0, 1e-9);      // still tool: idle all the task
  EXPECT_NEAR(*m.value("left.idle_time"), 0.0, 1e-12);      // 62.8 mm/s, never idle
  EXPECT_EQ(*m.value("left.movements"), 1.0);               // constant speed: one long movement
  EXPECT_EQ(*m.value("right.movements"), 0.0);
  EXPECT_NEAR(*m.value("left.peak_speed"), 2 * std::numbers::pi * 20.0 / 2.0 * gain, 0.01);
  EXPECT_TRUE(std::isnan(*m.value("ratio.path_length")));  // right path is zero
  EXPECT_EQ(*m.value("right.grasps"), 1.0);
  EXPECT_EQ(*m.value("left.grasps"), 1.0);
  // Thread force: 2 N for the 2 s of the grasp.
  EXPECT_NEAR(*m.value("right.thread_force_peak"), 2.0, 1e-12);
  EXPECT_NEAR(*m.value("right.thread_force_rms"), 2.0, 1e-9);
  EXPECT_NEAR(*m.value("right.thread_force_impulse"), 4.0, 1e-9);
  EXPECT_EQ(*m.value("right.thread_force_time_above"), 0.0);  // below the 3 N threshold
  EXPECT_EQ(*m.value("thread.breakage"), 0.0);
  EXPECT_EQ(*m.value("tissue.avulsion"), 0.0);
  EXPECT_EQ(*m.value("puncture.count"), 2.0);
  EXPECT_NEAR(*m.value("puncture.error_max"), 1.0, 1e-12);
  EXPECT_NEAR(*m.value("puncture.error_mean"), 0.75, 1e-12);
  EXPECT_NEAR(*m.value("puncture.error_total"), 1.5, 1e-12);
  EXPECT_NEAR(*m.value("slit_gap"), 1.5, 1e-12);
  EXPECT_EQ(*m.value("knot.tied"), 1.0);
  EXPECT_EQ(*m.value("knot.throws"), 2.0);
  EXPECT_EQ(*m.value("knot.type_correct"), 1.0);
  EXPECT_NEAR(*m.value("knot.slip"), 0.4, 1e-12);
  EXPECT_EQ(*m.value("knot.secure"), 1.0);
  EXPECT_EQ(*m.value("knot.insecure"), 0.0);
  EXPECT_EQ(*m.value("device.faults"), 1.0);
  EXPECT_EQ(m.find("time")->unit, "s");
  EXPECT_EQ(m.find("left.path_length")->unit, "mm");
}

// Issue 22.2: 0.05 mm of white sensor noise on every axis of both tools, as a real tracker gives.
// On raw samples it made 186 mm of path 665 mm and the idle time 0. Filtered, the moving tool's
// path and speed change by less than 1% and the still tool is still idle the whole task.
TEST(ComputeMetrics, SensorNoiseChangesNeitherPathNorIdleTime) {
  const AttemptTrace clean = synthetic_attempt();
  AttemptTrace noisy = clean;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 5e-5);
  for (auto& track : noisy.instruments) {
    for (auto& p : track.tip_position) {
      for (double& c : p) c += noise(rng);
    }
  }
  const MetricSet a = compute_metrics(clean), b = compute_metrics(noisy);
  EXPECT_NEAR(*b.value("left.path_length"), *a.value("left.path_length"), 0.01 * *a.value("left.path_length"));
  EXPECT_NEAR(*b.value("left.peak_speed"), *a.value("left.peak_speed"), 0.01 * *a.value("left.peak_speed"));
  EXPECT_EQ(*b.value("left.movements"), *a.value("left.movements"));
  EXPECT_LT(*b.value("right.path_length"), 5.0);  // mm over 8 s of a still tool
  EXPECT_NEAR(*b.value("right.idle_time"), 8.0, 1e-9);
  MetricOptions raw;
  raw.position_lowpass_hz = 0;  // the control: without the filter the noise is path
  EXPECT_GT(*compute_metrics(noisy, raw).value("right.path_length"), 100.0);
}

// A 1 mm tremor at 10 Hz on the moving tool: the path hardly changes (the filter takes it out), but
// <side>.tremor shows it. Between the two filters a 10 Hz sine keeps the difference of the gains,
// 1/(1+(10/15)^4) - 1/(1+(10/6)^4) = 0.721, of its 0.707 mm RMS: 0.51 mm. Sensor noise of 0.05 mm
// puts about 0.05 x sqrt(2 x 9 Hz / 1000 Hz) x sqrt 3 = 0.012 mm there; a still tool has none.
TEST(ComputeMetrics, TremorIsMeasuredBetweenTheMotionBandAndTheNoise) {
  AttemptTrace trace = synthetic_attempt();
  auto& left = trace.instruments[0];
  for (std::size_t i = 0; i < left.time.size(); ++i) left.tip_position[i][2] += 0.001 * std::sin(2 * std::numbers::pi * 10 * left.time[i]);
  const MetricSet m = compute_metrics(trace);
  const double w15 = std::tan(std::numbers::pi * 10 / 1000) / std::tan(std::numbers::pi * 15.0 / 1000);
  const double w6 = std::tan(std::numbers::pi * 10 / 1000) / std::tan(std::numbers::pi * 6.0 / 1000);
  const double expected = (1 / (1 + std::pow(w15, 4)) - 1 / (1 + std::pow(w6, 4))) * 1.0 / std::sqrt(2.0);
  EXPECT_NEAR(*m.value("left.tremor"), expected, 0.01 * expected);
  EXPECT_NEAR(*m.value("right.tremor"), 0.0, 1e-9);
  const MetricSet clean = compute_metrics(synthetic_attempt());
  EXPECT_LT(*clean.value("left.tremor"), 0.01);  // a 0.5 Hz circle is all motion band
  EXPECT_NEAR(*m.value("left.path_length"), *clean.value("left.path_length"), 0.02 * *clean.value("left.path_length"));

  AttemptTrace noisy = synthetic_attempt();
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 5e-5);
  for (auto& p : noisy.instruments[1].tip_position) {
    for (double& c : p) c += noise(rng);
  }
  EXPECT_LT(*compute_metrics(noisy).value("right.tremor"), 0.03);
}

TEST(ComputeMetrics, BreakageAvulsionAndInsecureKnotAreFlagged) {
  AttemptTrace trace = synthetic_attempt();
  trace.thread_breaking_load = 1.5;  // below the 2 N pull
  trace.events.insert(trace.events.begin() + 3, Event{6.0, EventKind::avulsion, -1, {}, ""});
  trace.knot_slip = 0.003;
  MetricOptions options;
  options.required_knot = KnotType::kSurgeon;
  const MetricSet m = compute_metrics(trace, options);
  EXPECT_EQ(*m.value("thread.breakage"), 1.0);
  EXPECT_EQ(*m.value("tissue.avulsion"), 1.0);
  EXPECT_EQ(*m.value("knot.secure"), 0.0);
  EXPECT_EQ(*m.value("knot.insecure"), 1.0);
  EXPECT_EQ(*m.value("knot.type_correct"), 0.0);
  trace.knot_slip = kNotMeasured;
  trace.knot_untied_under_load = true;  // pulled apart: insecure even without a slip figure
  EXPECT_EQ(*compute_metrics(trace, options).value("knot.secure"), 0.0);
  trace.knot_untied_under_load = false;
  trace.knot_slip = 0.003;

  trace.thread_breaking_load = 2.5;
  EXPECT_EQ(*compute_metrics(trace, options).value("thread.breakage"), 0.0);
  trace.events.push_back({9.8, EventKind::thread_breakage, 1, {}, ""});
  EXPECT_EQ(*compute_metrics(trace, options).value("thread.breakage"), 1.0);
}

TEST(ComputeMetrics, UnmeasuredQuantitiesAreAbsentNotZero) {
  AttemptTrace trace = synthetic_attempt();
  trace.knot_slip = kNotMeasured;
  trace.slit_gap = kNotMeasured;
  trace.target_marks.clear();
  const MetricSet m = compute_metrics(trace, {});
  EXPECT_EQ(m.find("knot.slip"), nullptr);
  EXPECT_EQ(m.find("knot.secure"), nullptr);
  EXPECT_EQ(m.find("slit_gap"), nullptr);
  EXPECT_EQ(m.find("puncture.error_max"), nullptr);
  EXPECT_EQ(m.find("knot.type_correct"), nullptr);
}

TEST(ComputeMetrics, PerMovementSmoothnessOfIdenticalBellsIsOneBellsSmoothness) {
  // Left tool: 4 identical reaches along x (speed bells of 0.1 m/s peak, 1 s apart); every
  // movement segment is the same bell, so the per-movement SPARC is that of one Gaussian bell,
  // which does not depend on its time scale: the reference vector's -1.414. The tails are cut at
  // the valleys here (at about 1e-17 of the peak) instead of at exp(-5) = 0.7% in the reference
  // vector, and the 20 ms smoothing widens each bell a little: hence the 0.01 tolerance (seen:
  // -1.4159). The whole-task values, four bells over 4 s, must be worse.
  AttemptTrace trace;
  InstrumentTrack& t = trace.instruments[0];
  double x = 0.0;
  for (int i = 0; i <= 4000; ++i) {
    const double time = i * 0.001;
    double v = 0.0;
    for (int k = 0; k < 4; ++k) v += 0.1 * std::exp(-std::pow((time - 0.5 - k) / 0.08, 2));
    x += v * 0.001;
    t.push_back({.time = time, .tip_position = {x, 0.0, 0.1}});
  }
  MetricOptions options;
  options.task_start = TaskStart::first_sample;
  options.task_end = TaskEnd::last_sample;
  const MetricSet m = compute_metrics(trace, options);
  EXPECT_EQ(*m.value("left.movements"), 4.0);
  EXPECT_NEAR(*m.value("left.sparc_per_movement"), -1.414, 0.01);
  EXPECT_GT(*m.value("left.ldlj_per_movement"), *m.value("left.ldlj"));
  EXPECT_LT(*m.value("left.sparc"), *m.value("left.sparc_per_movement"));
}

TEST(ComputeMetrics, EconomyAgainstItselfIsOne) {
  const AttemptTrace trace = synthetic_attempt();
  const MetricSet m = compute_metrics(trace, {}, &trace);
  EXPECT_DOUBLE_EQ(*m.value("economy.path_length"), 1.0);
  EXPECT_DOUBLE_EQ(*m.value("economy.time"), 1.0);
}

TEST(ComputeMetrics, EconomyFromPrecomputedExpertMetricsIsTheSame) {
  const AttemptTrace trainee = synthetic_attempt();
  AttemptTrace expert = synthetic_attempt();
  expert.events[3].time = 5.0;
  MetricSet m = compute_metrics(trainee, {});
  add_economy_metrics(m, compute_metrics(expert, {}));
  EXPECT_EQ(*m.value("economy.time"), *compute_metrics(trainee, {}, &expert).value("economy.time"));
  MetricSet empty_expert;
  add_economy_metrics(m, empty_expert);  // nothing to compare with: NaN, not a crash
  EXPECT_TRUE(std::isnan(*m.value("economy.time")));
}

TEST(ComputeMetrics, EconomyAgainstAFasterExpert) {
  const AttemptTrace trainee = synthetic_attempt();
  AttemptTrace expert = synthetic_attempt();
  expert.events[3].time = 5.0;  // knot done at 5 s: 4 s of task, 2 circles
  const MetricSet m = compute_metrics(trainee, {}, &expert);
  EXPECT_NEAR(*m.value("economy.time"), 2.0, 1e-12);
  EXPECT_NEAR(*m.value("economy.path_length"), 2.0, 1e-9);
}

TEST(ComputeMetrics, RatiosNeedBothTools) {
  AttemptTrace trace = synthetic_attempt();
  // Right tool moves on a circle of half the radius: left/right path ratio 2.
  for (std::size_t i = 0; i < trace.instruments[1].size(); ++i) {
    const Vec3& p = trace.instruments[0].tip_position[i];
    trace.instruments[1].tip_position[i] = {p[0] / 2, p[1] / 2, p[2]};
  }
  EXPECT_NEAR(*compute_metrics(trace, {}).value("ratio.path_length"), 2.0, 1e-9);
  trace.instruments[1] = InstrumentTrack{};
  const MetricSet one_tool = compute_metrics(trace, {});
  EXPECT_EQ(one_tool.find("ratio.path_length"), nullptr);
  EXPECT_EQ(one_tool.find("right.path_length"), nullptr);
}

TEST(MetricCatalog, NamesEveryMetricComputed) {
  const AttemptTrace trace = synthetic_attempt();
  MetricOptions options;
  options.required_knot = KnotType::kSquare;
  const MetricSet all = compute_metrics(trace, options, &trace);
  for (const Metric& metric : all.metrics())
    EXPECT_TRUE(is_known_metric(metric.name)) << metric.name;
  EXPECT_TRUE(is_known_metric("right.speed_peaks_over_150_mm_s"));
  EXPECT_FALSE(is_known_metric("right.speed_peaks_over_fast_mm_s"));
  EXPECT_FALSE(is_known_metric("middle.path_length"));
  EXPECT_FALSE(is_known_metric("tme"));
}

// Needle events as the real-time loop reports them: at a hand-off the taker's grasp and the
// giver's release share one instant, in instrument order (left first).
Event needle_event(double time, EventKind kind, int instrument) {
  Event e{time, kind, instrument, {}, kind == EventKind::grasp ? "needle grasped" : "needle released"};
  e.object = GraspedObject::needle;
  return e;
}

TEST(NeedleMetrics, HandOffsAreCountedWhicheverOrderAnInstantReportsThem) {
  AttemptTrace trace;
  trace.events = {needle_event(0.0, EventKind::grasp, 1),                                       // the scene's hold
                  needle_event(1.0, EventKind::grasp, 0), needle_event(1.0, EventKind::release, 1),  // right -> left
                  needle_event(2.0, EventKind::release, 0), needle_event(2.0, EventKind::grasp, 1)}; // left -> right
  const MetricSet m = compute_metrics(trace, {});
  EXPECT_EQ(*m.value("needle.transfers"), 2.0);
  EXPECT_EQ(*m.value("needle.drops"), 0.0);
  EXPECT_EQ(*m.value("right.holds_needle_at_end"), 1.0);
  EXPECT_EQ(*m.value("left.holds_needle_at_end"), 0.0);
  EXPECT_EQ(m.find("needle.transfers")->unit, "count");
  for (const Metric& metric : m.metrics()) EXPECT_TRUE(is_known_metric(metric.name)) << metric.name;
}

TEST(NeedleMetrics, ADroppedNeedlePickedUpByTheOtherHandIsNoHandOff) {
  AttemptTrace trace;
  trace.events = {needle_event(0.0, EventKind::grasp, 1), needle_event(1.0, EventKind::release, 1),
                  needle_event(1.5, EventKind::grasp, 0)};
  MetricOptions options;
  options.task_end = TaskEnd::last_event;
  const MetricSet m = compute_metrics(trace, options);
  EXPECT_EQ(*m.value("needle.transfers"), 0.0);
  EXPECT_EQ(*m.value("needle.drops"), 1.0);
  EXPECT_EQ(*m.value("left.holds_needle_at_end"), 1.0);
  // Thread grasps and releases are no needle hand-offs.
  AttemptTrace thread;
  thread.events = {{0.0, EventKind::grasp, 1, {}, "node 3 grasped"}, {1.0, EventKind::grasp, 0, {}, "node 9 grasped"}};
  for (Event& e : thread.events) e.object = GraspedObject::thread;
  EXPECT_EQ(compute_metrics(thread, {}).find("needle.transfers"), nullptr);  // no needle: not measured
}

TEST(NeedleMetrics, OnlyHandOffsInTheTaskIntervalCountAndTheHolderIsTakenAtItsEnd) {
  AttemptTrace trace;
  trace.events = {needle_event(0.0, EventKind::grasp, 1), needle_event(1.0, EventKind::grasp, 0),
                  needle_event(1.0, EventKind::release, 1), {2.0, EventKind::knot_complete, -1, {}, ""},
                  needle_event(3.0, EventKind::grasp, 1), needle_event(3.0, EventKind::release, 0)};
  const MetricSet m = compute_metrics(trace, {});  // first grasp .. knot complete: 0 .. 2 s
  EXPECT_EQ(*m.value("needle.transfers"), 1.0);
  EXPECT_EQ(*m.value("left.holds_needle_at_end"), 1.0);
  EXPECT_EQ(*m.value("right.holds_needle_at_end"), 0.0);
}

}  // namespace
}  // namespace lapknot::assess
