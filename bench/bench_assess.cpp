// All metrics of a 10-minute attempt recorded at 1 kHz (600k samples per instrument): the goal is
// under 1 s (issue 6). The trajectory is a deterministic mix of slow reaches and tremor, with
// grasps and a tissue force track at the same rate, so every metric does real work.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>

#include "lapknot/assess/attempt_metrics.hpp"

namespace {

using namespace lapknot::assess;

AttemptTrace ten_minute_attempt() {
  AttemptTrace trace;
  const int n = 600'000;
  for (int side = 0; side < 2; ++side) {
    InstrumentTrack& t = trace.instruments[side];
    t.time.resize(n);
    t.tip_position.resize(n);
    t.trocar_direction.resize(n);
    t.insertion_depth.resize(n);
    t.roll.resize(n);
    t.jaw_opening.resize(n);
    t.thread_force.resize(n);
    t.grasping.resize(n);
    std::uint32_t noise = 12345u + side;
    for (int i = 0; i < n; ++i) {
      const double s = i * 0.001;
      noise = noise * 1664525u + 1013904223u;  // LCG: cheap, deterministic sensor noise
      const double jitter = (static_cast<double>(noise >> 8) / 16777216.0 - 0.5) * 2e-5;
      t.time[i] = s;
      t.tip_position[i] = {0.03 * std::sin(0.7 * s + side) + jitter, 0.02 * std::sin(1.3 * s) + 0.002 * std::sin(9 * s),
                           0.1 + 0.01 * std::cos(0.4 * s)};
      const double yaw = 0.3 * std::sin(0.2 * s), pitch = 0.2 * std::cos(0.3 * s);
      t.trocar_direction[i] = {std::sin(yaw) * std::cos(pitch), std::sin(pitch), std::cos(yaw) * std::cos(pitch)};
      t.insertion_depth[i] = 0.12 + 0.02 * std::sin(0.5 * s);
      t.roll[i] = std::remainder(0.8 * s, 6.283185307179586);
      t.jaw_opening[i] = 0.5 + 0.5 * std::sin(0.1 * s);
      const bool grasping = std::fmod(s, 20.0) < 12.0;
      t.grasping[i] = grasping;
      t.thread_force[i] = grasping ? Vec3{0.5, 1.0 + std::sin(2 * s), 0.2} : Vec3{0, 0, 0};
    }
  }
  trace.tissue.time = trace.instruments[0].time;
  trace.tissue.force.resize(n);
  for (int i = 0; i < n; ++i) trace.tissue.force[i] = {0.0, 0.0, 1.5 + std::sin(0.05 * i)};
  for (int k = 0; k < 30; ++k) {
    trace.events.push_back({k * 20.0, EventKind::grasp, k % 2, {}, ""});
    trace.events.push_back({k * 20.0 + 12.0, EventKind::release, k % 2, {}, ""});
  }
  trace.events.push_back({599.9, EventKind::knot_complete, -1, {}, ""});
  trace.puncture_positions = {{0.0, 0.0, 0.0}, {0.02, 0.0, 0.0}};
  trace.target_marks = {{0.0, 0.0005, 0.0}, {0.0205, 0.0, 0.0}};
  trace.knot_type = lapknot::KnotType::kSquare;
  trace.knot_slip = 0.0002;
  return trace;
}

void BM_AllMetricsTenMinutes1kHz(benchmark::State& state) {
  const AttemptTrace trace = ten_minute_attempt();
  MetricOptions options;
  options.required_knot = lapknot::KnotType::kSquare;
  for (auto _ : state) {
    MetricSet metrics = compute_metrics(trace, options);
    benchmark::DoNotOptimize(metrics);
  }
  state.counters["samples_per_instrument"] = static_cast<double>(trace.instruments[0].size());
}
BENCHMARK(BM_AllMetricsTenMinutes1kHz)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_AllMetricsWithExpertReference(benchmark::State& state) {
  const AttemptTrace trace = ten_minute_attempt();
  for (auto _ : state) {
    MetricSet metrics = compute_metrics(trace, {}, &trace);
    benchmark::DoNotOptimize(metrics);
  }
}
BENCHMARK(BM_AllMetricsWithExpertReference)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace
