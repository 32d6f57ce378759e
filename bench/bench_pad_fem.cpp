// One step of the deformable pad (physics/src/pad_fem.cpp) at haptic rate (dt = 1 ms), for a few
// cell sizes and both solvers; the stitch pulls on two punctures across the slit, as a knot would.
// Counters: the mesh (nodes, elements, free dofs) and the mean time of each stage (us).
#include <benchmark/benchmark.h>

#include "lapknot/physics/pad_fem.hpp"

using namespace lapknot::physics;

namespace {

// range(0): cell size in tenths of a millimetre; range(1): 0 LDLT, 1 conjugate gradient.
void BM_PadStep(benchmark::State& bench) {
  PadFemDefinition definition;
  definition.cell_size = 1e-4 * static_cast<double>(bench.range(0));
  definition.solver = bench.range(1) == 0 ? PadSolver::ldlt : PadSolver::conjugate_gradient;
  const PadFemModel model = make_pad_fem_model(definition);
  PadFemState state = make_pad_fem_state(model);
  PadFemWorkspace workspace(model);
  const int minus = state.add_puncture(model, Vec3(-0.004, 0, -0.001));
  const int plus = state.add_puncture(model, Vec3(0.004, 0, -0.001));
  PadProfile total;
  double cg_iterations = 0;
  int64_t step = 0;
  for (auto _ : bench) {
    // A tug that rises and falls, so the faces meet and part and the solver's warm start is tested.
    const double force = 0.3 * (1 + std::sin(0.01 * static_cast<double>(step++)));
    state.apply_force(model, minus, force * model.normal_W);
    state.apply_force(model, plus, -force * model.normal_W);
    step_pad(model, state, workspace, 1e-3);
    total.rotations += workspace.profile.rotations;
    total.assemble += workspace.profile.assemble;
    total.solve += workspace.profile.solve;
    total.integrate += workspace.profile.integrate;
    cg_iterations += workspace.last_cg_iterations;
  }
  const double steps = static_cast<double>(std::max<int64_t>(step, 1));
  bench.counters["nodes"] = model.node_count();
  bench.counters["elements"] = model.element_count();
  bench.counters["dofs"] = model.dof_count;
  bench.counters["rotations_us"] = 1e6 * total.rotations / steps;
  bench.counters["assemble_us"] = 1e6 * total.assemble / steps;
  bench.counters["solve_us"] = 1e6 * total.solve / steps;
  bench.counters["cg_iterations"] = cg_iterations / steps;
}

}  // namespace

BENCHMARK(BM_PadStep)
    ->ArgsProduct({{25, 34, 42, 50}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);
