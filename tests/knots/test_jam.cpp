// Knots in the physics (issue 30): the start shapes of the jam matrix (test_jam_matrix.cpp), what
// the continuous pass-through guard prevents, and the shared reproduction of a trefoil pulled into
// its jam at hand speed.
#include <gtest/gtest.h>

#include <string>

#include "knot_cases.hpp"
#include "lapknot/engine/scene.hpp"
#include "lapknot/physics/simulator.hpp"

using namespace lapknot;
using namespace lapknot::knots_testing;


TEST(JamShapes, EveryStartShapeIsItsKnot) {
  for (const KnotCase& knot : kKnots) {
    for (Start start : {Start::Smooth, Start::Sharp, Start::Loose}) {
      EXPECT_EQ(to_string(topology::classify_knot(start_shape(knot, start)).type), knot.name) << knot.name << " " << name_of(start);
    }
  }
}

TEST(JamShapes, SharpStartsHaveCornersNearARightAngle) {
  // What makes a start violent: the turn between consecutive links at the thread's resolution.
  for (const KnotCase& knot : kKnots) {
    const auto line = start_shape(knot, Start::Sharp);
    physics::ThreadMaterial material;
    double length = 0;
    for (std::size_t k = 1; k < line.size(); ++k) length += (line[k] - line[k - 1]).norm();
    material.node_count = static_cast<int>(length / 1.5e-3) + 1;
    material.length = 1.5e-3 * (material.node_count - 1);
    const auto model = physics::make_model(material);
    const auto state = physics::make_state_along(model, line);
    double sharpest = 0;
    for (int i = 1; i + 1 < model.node_count; ++i) {
      const physics::Vec3 a = (state.position[i] - state.position[i - 1]).normalized();
      const physics::Vec3 b = (state.position[i + 1] - state.position[i]).normalized();
      sharpest = std::max(sharpest, std::acos(std::clamp(a.dot(b), -1.0, 1.0)));
    }
    EXPECT_GT(sharpest * 180 / M_PI, 60) << knot.name;
  }
}

TEST(JamGuard, WithoutTheContinuousGuardATightenedSquareKnotPassesThroughItself) {
  // What the guard prevents (the same case with it on is in the matrix): the start-of-sub-step
  // side of a pair is wrong once the two lines have passed each other beyond the links' ends.
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  JamPull pull;
  pull.polyline = start_shape(kKnots[2], Start::Smooth);
  pull.options.pass_through_guard = false;
  const JamOutcome outcome = knots_testing::pull_into_jam(pull);
  report("square smooth 0.5, no guard", outcome);
  EXPECT_GT(outcome.pass_throughs, 0);
  EXPECT_GT(outcome.frames_changed, 0);
}

TEST(JamReproduction, TheSharedTrefoilKeepsItsKnotToTheEnd) {
  // ../shared/cases/trefoil-pulled-into-its-jam.json (copied to data/cases): an open trefoil whose
  // ends are driven apart at 0.25 m/s each until about 20 mm of slack is left, then held. It used
  // to pass through itself at the jam (13 mm of slack left, strain 12 %). Run as `lapknot
  // simulate` runs it, checked at every sub-step and every millisecond.
  if (kSanitizerBuild) GTEST_SKIP() << "77 s under ASan; the jam matrix's violent starts take the same code paths there";
  const engine::Scene scene = engine::load_scene(std::string(LAPKNOT_SOURCE_DIR) + "/data/cases/trefoil-pulled-into-its-jam.json");
  physics::Simulator sim(scene.model, scene.options);
  physics::ThreadState state = scene.initial;
  std::vector<physics::Vec3> previous = state.position, step_start = state.position;
  long retries_seen = 0;
  int pass_throughs = 0;
  sim.set_substep_observer([&](const physics::ThreadState& s) {
    if (sim.profile().retries != retries_seen) retries_seen = sim.profile().retries, previous = step_start;
    if (physics::testing::find_pass_through(previous, s.position).found()) ++pass_throughs;
    previous = s.position;
  });
  ASSERT_EQ(to_string(topology::classify_knot(state.position).type), "overhand");
  std::vector<physics::ControlNode> controls;
  const long steps = std::lround(scene.duration / scene.dt);
  int frames = 0, changed = 0;
  double max_strain = 0;
  for (long k = 1; k <= steps; ++k) {
    engine::controls_at(scene, scene.initial, k * scene.dt, controls);
    previous = step_start = state.position;
    const auto report = sim.step(state, controls, scene.dt);
    ASSERT_EQ(report.status, physics::StepStatus::Ok) << "t = " << state.time << " s, stage " << report.stage;
    max_strain = std::max(max_strain, sim.max_strain());
    ++frames;
    if (to_string(topology::classify_knot(state.position).type) != "overhand") ++changed;
  }
  EXPECT_EQ(changed, 0) << "of " << frames << " frames";
  EXPECT_EQ(pass_throughs, 0);
  EXPECT_GT(max_strain, 0.05) << "the knot is pulled into its jam";
}
