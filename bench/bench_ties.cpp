// The bundled scripted ties as whole sessions (issue 20): the single throw on
// data/scenes/instrument-tie.json, the square, granny, surgeon's and FLS knots on
// instrument-tie-long.json, each through training::run_session as a trainee would meet it (two
// scripted instruments, the FCL environment, the knot tracker). One session per iteration.
//
// Counters: ticks per CPU second and the real-time factor (simulated seconds per CPU second: above
// 1 is faster than real time), the tick's wall time p50 / p99 / max in microseconds (the loop's
// own measure; max is the machine as much as the physics on a shared host), ticks over 1 ms,
// physics sub-steps per tick, and each stage's share of the physics time (the simulator's stage
// profile: controls, refit, collide, forces, solve, integrate, project, check).
#include <benchmark/benchmark.h>

#include <string>

#include "lapknot/training/session.hpp"

using namespace lapknot;

namespace {

const std::string kRoot = LAPKNOT_SOURCE_DIR;

void tie_session(benchmark::State& st, const std::string& scene, const std::string& knot) {
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/" + scene;
  spec.devices = {"scripted:" + kRoot + "/data/trajectories/tie-" + knot + "-left.json",
                  "scripted:" + kRoot + "/data/trajectories/tie-" + knot + "-right.json"};
  physics::StageProfile profile;
  std::uint64_t over_budget = 0;
  spec.on_tick = [&](const engine::RealtimeLoop& loop) { profile = loop.simulator().profile(); };
  training::SessionResult last;
  double ticks = 0, simulated = 0;
  for (auto _ : st) {
    last = training::run_session(spec);
    ticks += static_cast<double>(last.stats.ticks);
    simulated += static_cast<double>(last.stats.ticks) * spec.loop.tick;
    over_budget = last.stats.overruns;
  }
  if (last.stats.physics_faults > 0) st.SkipWithError("physics faults in the tie");
  st.counters["ticks_per_cpu_s"] = benchmark::Counter(ticks, benchmark::Counter::kIsRate);
  st.counters["realtime_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
  st.counters["tick_p50_us"] = last.stats.tick_times.median * 1e6;
  st.counters["tick_p99_us"] = last.stats.tick_times.p99 * 1e6;
  st.counters["tick_max_us"] = last.stats.tick_times.max * 1e6;
  st.counters["ticks_over_1ms"] = static_cast<double>(over_budget);
  st.counters["substeps_per_tick"] = static_cast<double>(profile.substeps) / static_cast<double>(last.stats.ticks);
  double total = 0;
  for (double s : profile.seconds) total += s;
  for (int k = 0; k < physics::kStageCount; ++k) {
    st.counters[std::string("pct_") + std::string(physics::kStageNames[k])] = total > 0 ? 100 * profile.seconds[k] / total : 0;
  }
  st.SetLabel(std::string(to_string(last.knot.final.type)));
}

void BM_TieSingle(benchmark::State& st) { tie_session(st, "instrument-tie.json", "single"); }
void BM_TieSquare(benchmark::State& st) { tie_session(st, "instrument-tie-long.json", "square"); }
void BM_TieGranny(benchmark::State& st) { tie_session(st, "instrument-tie-long.json", "granny"); }
void BM_TieSurgeons(benchmark::State& st) { tie_session(st, "instrument-tie-long.json", "surgeon"); }
void BM_TieFls(benchmark::State& st) { tie_session(st, "instrument-tie-long.json", "fls"); }

}  // namespace

BENCHMARK(BM_TieSingle)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_TieSquare)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_TieGranny)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_TieSurgeons)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_TieFls)->Iterations(1)->Unit(benchmark::kSecond);
