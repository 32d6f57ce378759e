// One physics step: 120, 1,000 and 10,000 nodes; each integrator; with and without self-collision.
// The thread is 3-0 nylon held at one end, swinging under gravity (and, with self-collision, coiled
// into a loose overhand knot with straight tails, so that the tree and the contact passes have work).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "lapknot/physics/simulator.hpp"
#include "../tests/physics/physics_scenes.hpp"  // the overhand-knot shape the tests use

using namespace lapknot::physics;

namespace {

struct Bench {
  ThreadModel model;
  ThreadState state;
  std::vector<ControlNode> controls;
  double dt = 1e-3;
};

Bench make(int nodes, bool implicit, bool contact, double self_friction = 0) {
  ThreadMaterial m;
  m.length = 1.25e-3 * (nodes - 1);  // the paper's link length at every size: cost per node comparable
  m.node_count = nodes;
  Bench b;
  b.model = make_model(m);
  b.model.terms.self_contact = contact;
  b.model.terms.contact_projection = contact;
  b.model.self_friction = self_friction;
  if (contact) {
    // A loose overhand knot (a trefoil cut open, 5 mm per unit, about 100 links) with straight
    // tails making up the rest of the length: the tree, the narrow phase and the gap projection
    // all have work, as while a knot is being tied.
    const auto knot = lapknot::physics::testing::overhand_polyline(0.005, 0.0);
    double knot_length = lapknot::physics::testing::polyline_length(knot);
    const double tail = std::max(0.01, 0.5 * (m.length - knot_length) + 0.005);
    const auto line = lapknot::physics::testing::overhand_polyline(0.005, tail);
    b.state = make_state_along(b.model, line);
    ControlNode far_end;
    far_end.node = nodes - 1;
    far_end.position = b.state.position[nodes - 1];
    b.controls.push_back(far_end);
  } else {
    b.state = make_straight_state(b.model, Vec3::Zero(), Vec3(1, 0, 0));
  }
  ControlNode pin;
  pin.node = 0;
  pin.position = b.state.position[0];
  b.controls.insert(b.controls.begin(), pin);
  b.dt = implicit ? 1e-3 : 0.5 * explicit_stability_limit(b.model).dt_max;
  return b;
}

void step_benchmark(benchmark::State& st, bool implicit, bool contact, bool guard = true) {
  const int nodes = static_cast<int>(st.range(0));
  Bench b = make(nodes, implicit, contact);
  SimulatorOptions options;
  options.pass_through_guard = guard;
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
  // Seconds per node and step (shown with an SI prefix: 300n = 300 ns).
  st.counters["per_node"] = benchmark::Counter(nodes, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  st.counters["contacts"] = static_cast<double>(sim.contacts().size());
}

void BM_ImplicitStep(benchmark::State& st) { step_benchmark(st, true, false); }
void BM_ImplicitStepSelfCollision(benchmark::State& st) { step_benchmark(st, true, true); }
// The same without the continuous pass-through guard (SimulatorOptions::pass_through_guard): what
// the guard costs a step.
void BM_ImplicitStepSelfCollisionNoGuard(benchmark::State& st) { step_benchmark(st, true, true, false); }
// A jammed knot, held: the overhand above (120 nodes) pulled tight by its ends at 0.1 m/s until
// its ends pull with 1 N, then held still and stepped; range(0) is self_friction x 10, so the
// friction stage's cost (2K + 1 banded solves for K contacts) shows against the frictionless step;
// range(1) is 1 with the pass-through guard, 0 without.
void BM_JammedKnotStep(benchmark::State& st) {
  const double mu = 0.1 * static_cast<double>(st.range(0));
  Bench b = make(120, true, true, mu);
  SimulatorOptions options;
  options.pass_through_guard = st.range(1) != 0;
  Simulator sim(b.model, options);
  // Each end along its own tail, outwards.
  const auto& x = b.state.position;
  const Vec3 out0 = (x[0] - x[1]).normalized() * (0.1 * b.dt), out1 = (x[119] - x[118]).normalized() * (0.1 * b.dt);
  for (int k = 0; k < 2000; ++k) {
    b.controls[0].position += out0;
    b.controls[1].position += out1;
    if (sim.step(b.state, b.controls, b.dt).status != StepStatus::Ok) {
      st.SkipWithError(("tightening failed at step " + std::to_string(k)).c_str());
      return;
    }
    if (k > 100 && sim.control_forces()[1].norm() > 1.0) break;  // jammed
  }
  for (auto _ : st) {
    if (sim.step(b.state, b.controls, b.dt).status != StepStatus::Ok) {
      st.SkipWithError("step failed");
      break;
    }
  }
  st.counters["contacts"] = static_cast<double>(sim.contacts().size());
  st.counters["substeps"] = sim.last_substeps();
}
void BM_ExplicitStep(benchmark::State& st) { step_benchmark(st, false, false); }
void BM_ExplicitStepSelfCollision(benchmark::State& st) { step_benchmark(st, false, true); }

}  // namespace

BENCHMARK(BM_ImplicitStep)->Arg(120)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ImplicitStepSelfCollision)->Arg(120)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ImplicitStepSelfCollisionNoGuard)->Arg(120)->Arg(1000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_JammedKnotStep)->Args({0, 1})->Args({0, 0})->Args({2, 1})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ExplicitStep)->Arg(120)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ExplicitStepSelfCollision)->Arg(120)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
