// Instrument ties in the full simulation (issue 9), from the scene and trajectory files written by
// tools/make_ties.py. What is tested is what works so far: the right instrument takes the long end
// in its first keyframes and carries it around the left jaws, and the thread ends up wound on
// them (the C-loop), with no link passing through another at any step, no physics fault and no
// tension near the breaking load. The rest of the throw does not yet hold (see README, "Instrument
// ties"), so it is not claimed here.
#include <gtest/gtest.h>

#include <cmath>

#include "lapknot/physics/environment.hpp"
#include "lapknot/training/session.hpp"
#include "../physics/crossing_check.hpp"

using namespace lapknot;

namespace {
const std::string kRoot = LAPKNOT_SOURCE_DIR;

// Winding angle (rad) of the thread about the line (origin, axis), following the nodes from
// `from` to `to`: each link adds its signed turn about the axis, anticlockwise positive.
double winding_about(const std::vector<physics::Vec3>& x, int from, int to, const physics::Vec3& origin, const physics::Vec3& axis) {
  const physics::Vec3 d = axis.normalized();
  const physics::Vec3 e1 = (physics::Vec3::UnitZ() - d * d.z()).normalized();
  const physics::Vec3 e2 = d.cross(e1);
  auto angle = [&](int i) {
    const physics::Vec3 r = x[i] - origin;
    return std::atan2(r.dot(e2), r.dot(e1));
  };
  double total = 0;
  const int step = to > from ? 1 : -1;
  for (int i = from; i != to; i += step) {
    double turn = angle(i + step) - angle(i);
    while (turn > M_PI) turn -= 2 * M_PI;
    while (turn < -M_PI) turn += 2 * M_PI;
    total += turn;
  }
  return total;
}
}  // namespace

TEST(InstrumentTie, TheRightCarriesTheLongEndAroundTheLeftJawsIntoACLoop) {
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/instrument-tie.json";
  spec.devices[0] = "scripted:" + kRoot + "/data/trajectories/tie-single-left.json";
  spec.devices[1] = "scripted:" + kRoot + "/data/trajectories/tie-single-right.json";
  // The wrap is made by 2.2 s (tools/make_ties.py: grasp 0.25 s, circle 1.1 s, stand-off 0.3 s);
  // after that the left opens to take the tail.
  spec.max_duration = 2.2;
  std::vector<physics::Vec3> previous;
  int pass_throughs = 0;
  double peak_tension = 0;
  physics::Vec3 jaw_hinge = physics::Vec3::Zero(), jaw_axis = physics::Vec3::UnitX();
  spec.on_tick = [&](const engine::RealtimeLoop& loop) {
    const auto& x = loop.state().position;
    if (!previous.empty() && physics::testing::find_pass_through(previous, x).found()) ++pass_throughs;
    previous = x;
    peak_tension = std::max(peak_tension, loop.thread_force(1).norm());
    jaw_hinge = loop.environment()->instrument(0).tip();
    jaw_axis = loop.environment()->instrument(0).direction();
  };
  const auto r = training::run_session(spec);
  EXPECT_EQ(pass_throughs, 0);
  EXPECT_EQ(r.stats.physics_faults, 0u);
  int right_grasps = 0;
  for (const auto& e : r.events) {
    EXPECT_NE(e.kind, hw::EventKind::breakage) << e.text;
    if (e.kind == hw::EventKind::grasp && e.instrument == 1) {
      ++right_grasps;
      EXPECT_EQ(e.code, 3u);   // node 3 of the long end, the node the script puts between the jaws
      EXPECT_LT(e.t, 0.15);    // while the jaws close (0 .. 0.15 s)
    }
  }
  EXPECT_EQ(right_grasps, 1);
  // Below half the 31 N breaking load of 3-0 nylon. Measured: about 10 N at the end of the circle,
  // when the wrap tightens on the jaw; a gentler wrap (the lead's 1-2 N) is still to be scripted.
  EXPECT_LT(peak_tension, 0.5 * r.scene.model.breaking_load);
  // The long end, from where it leaves the tissue to the right's jaws, turns more than once about
  // the left jaws' axis, anticlockwise as scripted (sense +1), and lies on them: some node within
  // jaw radius + thread radius + skin (1.2 mm) plus 0.1 mm of the axis, between hinge and tip.
  const auto& x = r.final_state.position;
  int hole = 3;
  while (hole + 1 < static_cast<int>(x.size()) && x[hole + 1].z() > 2e-4) ++hole;
  const double turns = winding_about(x, hole, 3, jaw_hinge, jaw_axis) / (2 * M_PI);
  EXPECT_GT(turns, 1.0);
  double nearest = 1;
  for (int i = 3; i <= hole; ++i) {
    const physics::Vec3 rel = x[i] - jaw_hinge;
    const double along = rel.dot(jaw_axis);
    if (along < 0 || along > 0.015) continue;
    nearest = std::min(nearest, (rel - along * jaw_axis).norm());
  }
  EXPECT_LT(nearest, 1.3e-3);
}
