// The knot-security pull (training/security.hpp) on threads whose answer is known without it: the
// elastic stretch of a held thread against F L / EA, and a loop closed by a mere crossing (no
// throw), which a wound's pull draws right through. The order of real knots (tied in whole
// sessions) is tests/ties/test_knot_security.cpp.
#include <gtest/gtest.h>

#include <cmath>

#include "../physics/physics_scenes.hpp"
#include "lapknot/training/security.hpp"

using namespace lapknot;
using physics::Vec3;

namespace {

// 3-0 nylon through a straight 10 mm bite along x (its nodes pinned, as in the tie scenes), both
// strands rising 6 mm to cross one diameter apart above the bite's middle and going on as ears:
// a closed loop with nothing but a crossing to hold it.
engine::Scene crossing_loop_scene() {
  const double mm = 1e-3, r = 0.1 * mm;  // half the diameter: the strands touch at the crossing
  const std::vector<Vec3> polyline = {Vec3(5 * mm, 2 * r, 12 * mm), Vec3(0, r, 6 * mm),  Vec3(-5 * mm, 0, 0),
                                      Vec3(5 * mm, 0, 0),           Vec3(0, -r, 6 * mm), Vec3(-5 * mm, -2 * r, 12 * mm)};
  engine::Scene scene;
  scene.name = "crossing loop";
  scene.model = physics::make_model(physics::testing::nylon(0.041, 52));
  scene.initial = physics::make_state_along(scene.model, polyline);
  scene.dt = 1e-3;
  for (int i = 0; i < scene.model.node_count; ++i) {
    if (std::abs(scene.initial.position[i].z()) > 1e-9) continue;
    engine::SceneControl pin;
    pin.node = i;
    scene.controls.push_back(pin);
  }
  return scene;
}

}  // namespace

TEST(KnotSecurity, StrandStretchOfAHeldThreadIsTensionTimesLengthOverEA) {
  // A straight 40 mm thread held at one end and pulled at the other with 5 N comes to rest at
  // F L / EA longer (EA = the link's stretch stiffness times its rest length).
  physics::ThreadModel model = physics::make_model(physics::testing::nylon(0.040, 51));
  model.terms.gravity = false;
  physics::Simulator sim(model);
  physics::ThreadState state = physics::make_straight_state(model, Vec3::Zero(), Vec3::UnitX());
  const int last = model.node_count - 1;
  const double force = 5.0;
  std::vector<physics::ControlNode> controls = {physics::testing::pin(0, Vec3::Zero())};
  physics::ControlNode pull;
  pull.node = last;
  pull.kind = physics::ControlNode::Kind::Force;
  pull.force = Vec3(force, 0, 0);
  controls.push_back(pull);
  ASSERT_TRUE(physics::testing::run(sim, state, controls, 1e-3, 500));
  const double ea = model.stretch_stiffness[0] * model.link_rest_length[0];
  const double expected = force * model.total_length() / ea;
  EXPECT_NEAR(training::strand_stretch(model, state, 0, last), expected, 0.02 * expected);
  // Half the thread stretches half as much.
  EXPECT_NEAR(training::strand_stretch(model, state, 0, last / 2), 0.5 * expected, 0.02 * expected);
}

TEST(KnotSecurity, FindsTheBiteAsTheScenesPinnedNodes) {
  const engine::Scene scene = crossing_loop_scene();
  const auto [first, last] = training::find_bite(scene, scene.initial);
  EXPECT_EQ(first, scene.controls.front().node);
  EXPECT_EQ(last, scene.controls.back().node);
  EXPECT_NEAR((scene.initial.position[last] - scene.initial.position[first]).norm(), 0.010, 0.0012);
  // Nothing pinned and no pad: no bite, and the pull says it measured nothing.
  engine::Scene bare = scene;
  bare.controls.clear();
  EXPECT_EQ(training::find_bite(bare, bare.initial).first, -1);
  const auto none = training::knot_security(bare, bare.initial);
  EXPECT_FALSE(none.bite_found);
  EXPECT_FALSE(none.held);
}

TEST(KnotSecurity, ALoopClosedByACrossingIsPulledRightThrough) {
  // No throw holds the loop: the crossing springs apart (nothing presses the strands together)
  // and the wound's pull draws both ears through, so the slip is all the thread outside the bite,
  // more than both ears beyond the crossing (~7.8 mm each), and the "knot" fails at once.
  const engine::Scene scene = crossing_loop_scene();
  training::SecurityPull pull;
  pull.peak_force = 5.0;
  pull.ramp_time = 0.5;
  pull.set_force = 0;  // not set first: setting would draw the loop down to the bite
  const auto r = training::knot_security(scene, scene.initial, pull);
  ASSERT_TRUE(r.bite_found);
  EXPECT_TRUE(r.completed);
  EXPECT_FALSE(r.broke);
  EXPECT_FALSE(r.held);
  EXPECT_EQ(to_string(r.type_after), "unknot");
  const double mm = 1e-3;
  const double ear = std::hypot(5 * mm, 6 * mm);  // each ear's length beyond the crossing
  const auto [first, last] = training::find_bite(scene, scene.initial);
  const double outside_bite = scene.model.total_length() - (last - first) * scene.model.link_rest_length[0];
  EXPECT_GT(r.slip, 2 * ear - 1.5 * mm);
  EXPECT_NEAR(r.slip, outside_bite, 0.1 * mm);
  EXPECT_GE(r.failure_force, 0.0);
  EXPECT_LT(r.failure_force, 1.0);
  ASSERT_FALSE(r.curve.empty());
  EXPECT_NEAR(r.curve.back().force, pull.peak_force, 1e-9);
  // With nothing to hold them, the edges ran apart at their speed limit for most of the ramp.
  EXPECT_GT(r.curve.back().opening, 0.5 * 2 * pull.max_edge_speed * pull.ramp_time);
}
