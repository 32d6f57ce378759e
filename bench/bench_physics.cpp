// One physics step: 120, 1,000 and 10,000 nodes; each integrator; with and without self-collision.
// The thread is 3-0 nylon held at one end, swinging under gravity (and, with self-collision, coiled
// into a helix of touching turns so that the tree and the contact passes have work to do).
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>

#include "lapknot/physics/simulator.hpp"

using namespace lapknot::physics;

namespace {

struct Bench {
  ThreadModel model;
  ThreadState state;
  std::vector<ControlNode> controls;
  double dt = 1e-3;
};

Bench make(int nodes, bool implicit, bool contact) {
  ThreadMaterial m;
  m.length = 1.25e-3 * (nodes - 1);  // the paper's link length at every size: cost per node comparable
  m.node_count = nodes;
  Bench b;
  b.model = make_model(m);
  b.model.terms.self_contact = contact;
  b.model.terms.contact_projection = contact;
  if (contact) {
    // A helix of radius 3 mm and pitch one diameter: every turn touches the next.
    std::vector<Vec3> helix;
    const double radius = 3e-3, pitch = 0.21e-3;
    const double turn_length = std::hypot(2 * std::numbers::pi * radius, pitch);
    const int samples = static_cast<int>(m.length / turn_length * 200) + 10;
    for (int k = 0; k <= samples; ++k) {
      const double a = 2 * std::numbers::pi * k / 200.0;
      helix.push_back(Vec3(radius * std::cos(a), radius * std::sin(a), pitch * a / (2 * std::numbers::pi)));
    }
    b.state = make_state_along(b.model, helix);
  } else {
    b.state = make_straight_state(b.model, Vec3::Zero(), Vec3(1, 0, 0));
  }
  ControlNode pin;
  pin.node = 0;
  pin.position = b.state.position[0];
  b.controls = {pin};
  b.dt = implicit ? 1e-3 : 0.5 * explicit_stability_limit(b.model).dt_max;
  return b;
}

void step_benchmark(benchmark::State& st, bool implicit, bool contact) {
  const int nodes = static_cast<int>(st.range(0));
  Bench b = make(nodes, implicit, contact);
  SimulatorOptions options;
  options.integrator = implicit ? Integrator::ImplicitEuler : Integrator::SemiImplicitEuler;
  // One physics step as timed here is one call without sub-step splitting: the adaptive splitting
  // multiplies it by the number of sub-steps a fast motion needs (reported by the study).
  options.adaptive_substeps = false;
  Simulator sim(b.model, options);
  for (int k = 0; k < 5; ++k) sim.step(b.state, b.controls, b.dt);
  for (auto _ : st) {
    const auto report = sim.step(b.state, b.controls, b.dt);
    if (report.status != StepStatus::Ok) {
      // A fault restores the state, so the loop goes on measuring steps, but say so.
      st.SkipWithError("step failed");
      break;
    }
  }
  st.counters["us_per_node"] = benchmark::Counter(static_cast<double>(st.iterations()) * nodes,
                                                  benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  st.counters["us_per_node"] = st.counters["us_per_node"] * 1e6;
  st.counters["contacts"] = static_cast<double>(sim.contacts().size());
}

void BM_ImplicitStep(benchmark::State& st) { step_benchmark(st, true, false); }
void BM_ImplicitStepSelfCollision(benchmark::State& st) { step_benchmark(st, true, true); }
void BM_ExplicitStep(benchmark::State& st) { step_benchmark(st, false, false); }
void BM_ExplicitStepSelfCollision(benchmark::State& st) { step_benchmark(st, false, true); }

}  // namespace

BENCHMARK(BM_ImplicitStep)->Arg(120)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ImplicitStepSelfCollision)->Arg(120)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ExplicitStep)->Arg(120)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ExplicitStepSelfCollision)->Arg(120)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
