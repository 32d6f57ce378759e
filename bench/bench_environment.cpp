// One physics step of a 120-node 3-0 nylon thread with the environment: two closed instruments
// and a pad. Near: the thread draped over one jaw, its tails towards the pad (the stiff nylon holds
// most of them just off it). Away: the instruments 10 cm up, the whole thread lying on the pad
// (every node in contact). Compare with BM_ImplicitStep/120 of bench_physics.cpp, the same thread
// with no environment.
#include <benchmark/benchmark.h>

#include "lapknot/physics/environment.hpp"

using namespace lapknot::physics;

namespace {

void environment_step(benchmark::State& st, bool near) {
  ThreadMaterial material;  // 120 nodes, 15 cm
  ThreadModel model = make_model(material);
  model.terms.self_contact = model.terms.contact_projection = false;
  model.terms.twist = model.terms.twist_coupling = false;
  EnvironmentDefinition def;
  const double away = near ? 0 : 0.1;
  for (int side : {-1, 1}) {
    InstrumentDefinition tool;
    tool.pose.pivot = Vec3(side * 0.02, -0.1, 0.004 + away);
    tool.pose.direction = Vec3(0, 1, 0);
    tool.pose.depth = 0.1;  // jaws from y = 0 to 15 mm, 4 mm above the pad
    def.instruments.push_back(tool);
  }
  def.pad = PadDefinition{};
  def.pad->centre = Vec3(0, 0, -0.005);
  def.pad->size = Vec3(0.2, 0.03, 0.01);  // wide enough for the whole thread to lie on it
  Environment env(def, model);
  // Over the first jaw (4 mm up, at y = 7.5 mm) and down to the pad on both sides.
  // Tails 0.15 mm up: inside the 0.1 mm penalty skin above the 0.1 mm radius, so they are in contact.
  const std::vector<Vec3> path = {Vec3(-0.08, 7.5e-3, 0.15e-3), Vec3(-0.03, 7.5e-3, 0.15e-3), Vec3(-0.02, 7.5e-3, 5.3e-3),
                                  Vec3(-0.01, 7.5e-3, 0.15e-3), Vec3(0.08, 7.5e-3, 0.15e-3)};
  ThreadState s = make_state_along(model, path);
  Simulator sim(model);
  for (int k = 0; k < 20; ++k) env.step(sim, s, {}, 1e-3);
  for (auto _ : st) {
    if (env.step(sim, s, {}, 1e-3).status != StepStatus::Ok) {
      st.SkipWithError("step failed");
      break;
    }
  }
  st.counters["broadphase_pairs"] = static_cast<double>(env.counters().broadphase_pairs);
  st.counters["contacts"] = static_cast<double>(env.counters().contacts);
}

void BM_EnvironmentStepNear(benchmark::State& st) { environment_step(st, true); }
void BM_EnvironmentStepAway(benchmark::State& st) { environment_step(st, false); }

}  // namespace

BENCHMARK(BM_EnvironmentStepNear)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EnvironmentStepAway)->Unit(benchmark::kMicrosecond);
