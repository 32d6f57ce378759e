// Tension at rest is the equilibrium's (issue 19.4): on a held, stitched thread left to come to
// rest, every free node's forces balance (the tensions of its two links, its bending, its weight,
// the loads of the punctures and instruments on it), so no link carries more than the
// equilibrium asks; and the instrument feels what the thread pulls on it with. Checked through a
// grasp, a release and a re-grasp, and a needle handed over to the other instrument and back.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "lapknot/physics/environment.hpp"
#include "lapknot/physics/forces.hpp"
#include "physics_scenes.hpp"

using namespace lapknot::physics;

namespace {

// No self-contact (nothing touches itself here) and no torsion: the static balance is of stretch,
// bending, weight and the environment's loads.
ThreadModel stitched_nylon(int nodes) { return lapknot::physics::testing::environment_nylon(nodes); }

struct Balance {
  double worst_residual = 0;  // N, the largest net force on a free node
  int worst_node = -1;
  double max_tension = 0;     // N, over the links
  std::vector<Vec3> net;      // N, the net static force on each node (driven ones included)
};

// The net static force on every node that is not driven (`driven`: pinned, held, the needle's).
// Velocity terms are left out: the thread is at rest (the caller checks the speeds).
Balance balance(const ThreadModel& m, const ThreadState& s, const Environment& env, const std::vector<char>& driven) {
  const int n = m.node_count;
  std::vector<Vec3> f(static_cast<std::size_t>(n), Vec3::Zero());
  Balance out;
  for (int i = 0; i + 1 < n; ++i) {
    const auto r = forces::stretch(s.position[i], s.position[i + 1], m.link_rest_length[i], m.stretch_stiffness[i]);
    f[i + 1] += r.force_on_b;
    f[i] -= r.force_on_b;
    out.max_tension = std::max(out.max_tension, link_tension(m, s, i));
  }
  for (int i = 1; i + 1 < n; ++i) {
    const auto r = forces::bend(s.position[i - 1], s.position[i], s.position[i + 1], m.bend_stiffness[i]);
    for (int a = 0; a < 3; ++a) f[i - 1 + a] += r.force[a];
  }
  for (int i = 0; i < n; ++i) f[i] += m.node_mass[i] * m.gravity;
  for (const NodeLoad& load : env.loads()) f[load.node] += load.force;
  out.net = f;
  for (int i = 0; i < n; ++i) {
    if (driven[i]) continue;
    if (f[i].norm() > out.worst_residual) {
      out.worst_residual = f[i].norm();
      out.worst_node = i;
    }
  }
  return out;
}

double fastest(const ThreadState& s) {
  double v = 0;
  for (const Vec3& x : s.velocity) v = std::max(v, x.norm());
  return v;
}

// The issue asks for a few per cent; 1% of the largest tension is used. At rest the backward Euler
// step's fixed point is the static balance itself: the residual is bounded by a node's mass times
// its last velocity change per step (4.5e-8 kg x 1e-4 m/s / 1 ms, 5e-9 N; the thread is at rest to
// 1e-4 m/s, checked), and the punctures' regularised friction holds nothing at rest. Measured:
// 4e-13 N against tensions of 1.1-5.8 N.
constexpr double kShare = 0.01;

}  // namespace

TEST(Equilibrium, HeldStitchedThreadAtRestThroughGraspReleaseAndRegrasp) {
  // 5 cm of 3-0 nylon pinned at both ends, through two punctures at x = -15 and -8 mm; jaws over its
  // middle close on it, lift it 5 mm and hold; open and wait; close again, lift, hold.
  const ThreadModel model = stitched_nylon(41);
  const int n = model.node_count;
  EnvironmentDefinition def;
  InstrumentDefinition tool;
  tool.pose.pivot = Vec3(0, 0, 0.1);
  tool.pose.direction = Vec3(0, 0, -1);
  tool.pose.depth = 0.1 - 7e-3;
  tool.pose.jaw_opening = 1;
  def.instruments.push_back(tool);
  PunctureDefinition a, b;
  a.position = Vec3(-0.015, 0, 0);
  b.position = Vec3(-0.008, 0, 0);
  b.entry = false;
  def.stitch = {a, b};
  Environment env(def, model);
  ThreadState s = make_straight_state(model, Vec3(-0.025, 0, 0), Vec3::UnitX());
  Simulator sim(model);
  const ControlNode ends[2] = {lapknot::physics::testing::pin(0, s.position[0]), lapknot::physics::testing::pin(n - 1, s.position[n - 1])};
  TrocarPose pose = tool.pose;
  auto run = [&](int steps, auto&& change) {
    for (int k = 0; k < steps; ++k) {
      change(k);
      env.set_instrument_pose(0, pose);
      ASSERT_EQ(env.step(sim, s, ends, 1e-3).status, StepStatus::Ok) << "step " << k;
    }
  };
  auto driven = [&] {
    std::vector<char> d(static_cast<std::size_t>(n), 0);
    d[0] = d[n - 1] = 1;
    if (const int held = env.grasp().instruments[0].grasped_node; held >= 0) d[held] = 1;
    return d;
  };
  std::vector<double> held_tensions;
  for (int round = 0; round < 2; ++round) {
    SCOPED_TRACE(round == 0 ? "grasp" : "re-grasp");
    run(100, [&](int k) { pose.jaw_opening = std::max(0.0, 1 - k / 80.0); });  // close in 80 ms
    const int held = env.grasp().instruments[0].grasped_node;
    ASSERT_EQ(held, n / 2);
    run(200, [&](int) { pose.depth -= 5e-3 / 200; });  // lift 5 mm
    run(1500, [&](int) {});                             // hold 1.5 s
    ASSERT_LT(fastest(s), 1e-4);
    const Balance at_rest = balance(model, s, env, driven());
    // Lifting the middle of a pinned 5 cm thread 5 mm strains it by ~2% (about 1.9 N).
    EXPECT_GT(at_rest.max_tension, 1.0);
    EXPECT_LT(at_rest.worst_residual, kShare * at_rest.max_tension) << "node " << at_rest.worst_node;
    // The instrument feels what the thread pulls on its node with: the two links' tension and the
    // bending there (0.15 N at the V the lift makes), with the node's weight.
    const Vec3 expected = at_rest.net[held];
    EXPECT_LT((env.grasp().instruments[0].force - expected).norm(), kShare * expected.norm()) << expected.transpose();
    held_tensions.push_back(at_rest.max_tension);
    // Open, and let the thread come back to rest between its pins.
    run(50, [&](int k) { pose.jaw_opening = std::min(1.0, k / 40.0); });
    ASSERT_EQ(env.grasp().instruments[0].grasped_node, -1);
    pose.depth += 5e-3;
    run(1500, [&](int) {});
    ASSERT_LT(fastest(s), 1e-4);
    const Balance released = balance(model, s, env, driven());
    EXPECT_LT(released.max_tension, 0.02);  // it lies straight between its pins, at rest length
    EXPECT_LT(released.worst_residual, 1e-3);
  }
  // The same hold twice gives the same tension.
  EXPECT_NEAR(held_tensions[1], held_tensions[0], 0.03 * held_tensions[0]);
}

TEST(Equilibrium, NeedleHandedOverAndBackKeepsTheStitchedThreadInBalance) {
  // A needle on node 0 held by instrument 0; its thread runs through a puncture to a pin that
  // keeps it taut (the far end pulled 0.3 mm past its rest length: 1.2% strain). Instrument 1
  // takes the needle, instrument 0 lets go; later instrument 0 takes it back at another point of
  // the arc and instrument 1 lets go. After each hand-over, held still: every free node is in
  // balance, and the tension is what the pin's pull asks, not two to four times it.
  const ThreadModel model = stitched_nylon(21);
  const int n = model.node_count;
  EnvironmentDefinition def;
  InstrumentDefinition giver, taker;
  for (InstrumentDefinition* d : {&giver, &taker}) {
    d->pose.direction = Vec3::UnitX();
    d->pose.depth = 0.1;
    d->pose.jaw_opening = 0;
  }
  giver.pose.pivot = Vec3(0.03, 0, 0.02) - 0.1 * Vec3::UnitX();
  taker.pose.pivot = Vec3(-0.03, 0, 0.02) - 0.1 * Vec3::UnitX();
  def.instruments = {giver, taker};
  def.needle = NeedleDefinition{};
  def.needle_start.position = Vec3(0, 0, 0.02);
  def.needle_start.held_by = 0;
  Environment env0(def, model);
  const Vec3 swage = env0.needle_swage();
  PunctureDefinition ring;
  ring.position = swage + Vec3(-0.012, 0, 0);
  ring.normal = Vec3::UnitX();
  def.stitch = {ring};
  Environment env(def, model);
  ThreadState s = make_straight_state(model, swage, Vec3(-1, 0, 0));
  Simulator sim(model);
  const Vec3 anchor = s.position[n - 1] + Vec3(-0.3e-3, 0, 0);
  const ControlNode far_end[1] = {lapknot::physics::testing::pin(n - 1, anchor)};
  // The frames of the arc's points at 1/2 and 1/4 of its samples: jaws along the arc plane's
  // normal, their width along the wire.
  const std::vector<Vec3> arc = env.needle_points();
  auto frame_at = [&](std::size_t k, Vec3& tip) {
    const Vec3 tangent = (arc[k + 1] - arc[k - 1]).normalized();
    const Vec3 normal = (arc[k + 1] - arc[k]).cross(arc[k - 1] - arc[k]).normalized();
    Eigen::Matrix3d frame;
    frame.col(1) = tangent;
    frame.col(2) = normal;
    frame.col(0) = tangent.cross(normal);
    tip = arc[k] - 0.5 * InstrumentGeometry{}.jaw_length * normal;
    return frame;
  };
  Vec3 tip1, tip0;
  const Eigen::Matrix3d frame1 = frame_at(arc.size() / 2, tip1);
  const Eigen::Matrix3d frame0 = frame_at(arc.size() / 4, tip0);
  double opening0 = 0, opening1 = 1;
  bool zero_by_tip = false;  // instrument 0 posed by its tip frame (the way back)
  auto run = [&](int steps, auto&& change) {
    for (int k = 0; k < steps; ++k) {
      change(k);
      if (zero_by_tip) {
        env.set_instrument_tip_pose(0, tip0, frame0, opening0);
      } else {
        TrocarPose p = giver.pose;
        p.jaw_opening = opening0;
        env.set_instrument_pose(0, p);
      }
      env.set_instrument_tip_pose(1, tip1, frame1, opening1);
      ASSERT_EQ(env.step(sim, s, far_end, 1e-3).status, StepStatus::Ok) << "step " << k;
    }
  };
  auto check = [&](const char* when) {
    SCOPED_TRACE(when);
    ASSERT_LT(fastest(s), 1e-4);
    std::vector<char> driven(static_cast<std::size_t>(n), 0);
    driven[0] = driven[n - 1] = 1;  // node 0 rides on the held needle
    const Balance b = balance(model, s, env, driven);
    const double pin_pull = link_tension(model, s, n - 2);
    EXPECT_GT(pin_pull, 0.5);
    EXPECT_LT(b.worst_residual, kShare * b.max_tension) << "node " << b.worst_node;
    EXPECT_LT(b.max_tension, 1.03 * pin_pull);  // no link beyond what the pin's pull asks
  };
  run(1000, [](int) {});  // settle in instrument 0
  ASSERT_EQ(env.needle_holder(), 0);
  check("held by instrument 0");
  run(101, [&](int k) { opening1 = 1.0 - k / 100.0; });  // instrument 1 closes on the wire
  ASSERT_EQ(env.needle_holder(), 1);
  run(51, [&](int k) { opening0 = k / 50.0; });  // instrument 0 lets go
  run(1000, [](int) {});
  ASSERT_EQ(env.needle_holder(), 1);
  check("handed to instrument 1");
  // Back: instrument 0, posed at the arc's quarter point, closes; instrument 1 opens.
  zero_by_tip = true;
  opening0 = 1;
  run(101, [&](int k) { opening0 = 1.0 - k / 100.0; });
  ASSERT_EQ(env.needle_holder(), 0);
  run(51, [&](int k) { opening1 = k / 50.0; });
  run(1000, [](int) {});
  ASSERT_EQ(env.needle_holder(), 0);
  check("handed back to instrument 0");
}
