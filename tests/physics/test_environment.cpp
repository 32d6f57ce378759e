// Environment tests (issue 4): contact and friction against instruments, grasping, the needle on
// the pad, punctures, sliding through a puncture, no tunnelling, avulsion.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <span>

#include "lapknot/physics/environment.hpp"
#include "lapknot/physics/forces.hpp"
#include "physics_scenes.hpp"

using namespace lapknot::physics;

namespace {

ThreadModel nylon(int nodes, bool gravity = true) { return lapknot::physics::testing::environment_nylon(nodes, gravity); }

// A closed instrument lying along +x with its tip at `tip` (jaws from tip to tip + 15 mm x).
InstrumentDefinition horizontal_instrument(const Vec3& tip, const Vec3& direction = Vec3::UnitX()) {
  InstrumentDefinition d;
  d.pose.direction = direction;
  d.pose.depth = 0.1;
  d.pose.pivot = tip - 0.1 * direction;
  d.pose.jaw_opening = 0;
  return d;
}

ControlNode force_control(int node, const Vec3& force) {
  ControlNode c;
  c.node = node;
  c.kind = ControlNode::Kind::Force;
  c.force = force;
  return c;
}

ControlNode pin(int node, const Vec3& position) {
  ControlNode c;
  c.node = node;
  c.position = position;
  return c;
}

}  // namespace

TEST(Environment, ThreadDrapedOverJawHangsSymmetrically) {
  // Limp: 3-0 nylon's bending stiffness alone holds 2.5 cm straight against its weight (droop
  // w L^3 / 8 EI = 0.3 mm), so bending is off to let the tails hang.
  ThreadModel model = nylon(41);
  model.terms.bend = false;
  EnvironmentDefinition def;
  def.instruments.push_back(horizontal_instrument(Vec3::Zero()));
  Environment env(def, model);
  const double jaw_radius = def.instruments[0].geometry.jaw_radius, r = 0.5 * model.diameter;
  // Straight across the jaw (along y) at mid-jaw, just above it.
  ThreadState s = make_straight_state(model, Vec3(7.5e-3, -0.025, jaw_radius + r + 0.05e-3), Vec3::UnitY());
  Simulator sim(model);
  for (int k = 0; k < 1500; ++k) ASSERT_EQ(env.step(sim, s, {}, 1e-3).status, StepStatus::Ok);
  const int n = model.node_count;
  // Mirror symmetry about the jaw's vertical plane: nothing in the setup breaks it, so the two sides
  // must agree to round-off of the contact (0.2 mm allows the discrete contact point to sit half a
  // link off the top on either side).
  for (int i = 0; i < n / 2; ++i) {
    EXPECT_NEAR(s.position[i].z(), s.position[n - 1 - i].z(), 0.2e-3) << i;
    EXPECT_NEAR(s.position[i].y(), -s.position[n - 1 - i].y(), 0.2e-3) << i;
  }
  // It hangs on the jaw: the middle rests on top, both tails hang down. Links of 1.25 mm over a
  // 1.1 mm radius make a polygon whose links touch the jaw and whose vertices stand out to
  // R / cos(32 deg) = 1.3 mm; the penalty skin lets a link sink up to 0.05 mm.
  EXPECT_GT(s.position[n / 2].z(), jaw_radius + r - 0.05e-3);
  EXPECT_LT(s.position[n / 2].z(), 1.35e-3);
  EXPECT_LT(s.position[0].z(), -0.015);
  EXPECT_LT(s.position[n - 1].z(), -0.015);
  for (const Vec3& p : s.position) EXPECT_GT(std::hypot(p.y(), p.z()), jaw_radius + 0.5 * r);
  // The jaw carries the whole thread: the instrument feels its weight, straight down (1%: the
  // thread still swings a little after 1.5 s).
  double mass = 0;
  for (double node : model.node_mass) mass += node;
  const Vec3 felt = env.grasp().instruments[0].contact_force;
  EXPECT_NEAR(felt.z(), -mass * 9.81, 0.01 * mass * 9.81);
  EXPECT_LT(std::hypot(felt.x(), felt.y()), 0.01 * mass * 9.81);
}

namespace {

// Tension ratio T2 / T1 at which a thread wrapped half around a shaft starts to slip (end speed
// over 5 mm/s) while T2 is ramped up slowly from T1.
double capstan_slip_ratio(double mu) {
  ThreadModel model = nylon(40, false);
  model.terms.bend = false;  // the capstan law is for a perfectly flexible rope
  EnvironmentDefinition def;
  InstrumentDefinition shaft;
  shaft.pose.direction = Vec3::UnitY();
  shaft.pose.pivot = Vec3(0, -0.1, 0);
  shaft.pose.depth = 0.2;  // tip at y = 0.1: the thread at y = 0 lies on the shaft
  def.instruments.push_back(shaft);
  def.friction = mu;
  Environment env(def, model);
  const double radius = shaft.geometry.shaft_radius + 0.5 * model.diameter + 0.02e-3;
  std::vector<Vec3> path;
  const double tail = 0.5 * (model.total_length() - std::numbers::pi * radius) + 2e-3;
  path.push_back(Vec3(-radius, 0, -tail));
  for (int k = 0; k <= 64; ++k) {
    const double a = std::numbers::pi * (1 - k / 64.0);
    path.push_back(Vec3(radius * std::cos(a), 0, radius * std::sin(a)));
  }
  path.push_back(Vec3(radius, 0, -tail));
  ThreadState s = make_state_along(model, path);
  Simulator sim(model);
  const double t1 = 0.5, dt = 1e-3;
  const int n = model.node_count;
  for (int k = 0; k < 6000; ++k) {
    const double t2 = t1 * (1 + 0.8 * std::max(0.0, k * dt - 0.2));  // hold, then ramp 0.8 T1 per second
    const ControlNode controls[2] = {force_control(0, Vec3(0, 0, -t1)), force_control(n - 1, Vec3(0, 0, -t2))};
    if (env.step(sim, s, controls, dt).status != StepStatus::Ok) return -1;
    if (k * dt > 0.2 && s.velocity[n - 1].z() < -5e-3) return t2 / t1;
  }
  return 1e9;
}

}  // namespace

TEST(Environment, CapstanHoldsThenSlipsAtExpMuTheta) {
  // Closed form: T2 / T1 = exp(mu pi) for a half wrap. The discrete wrap (about 7 contact points)
  // obeys prod (1 + mu sin(phi/2)) / (1 - mu sin(phi/2)) which is within 2% of it; the regularised
  // friction creeps at eps = 2 mm/s, so the 5 mm/s slip criterion fires at ~90-95% of the Coulomb
  // limit; the ramp adds a little dynamic lag. Hence the band [0.85, 1.08] x exp(mu pi).
  for (double mu : {0.15, 0.3}) {
    const double ratio = capstan_slip_ratio(mu);
    std::printf("mu %.2f slip ratio %.4f exp(mu pi) %.4f\n", mu, ratio, std::exp(mu * std::numbers::pi));
    const double expected = std::exp(mu * std::numbers::pi);
    EXPECT_GT(ratio, 0.85 * expected) << "mu " << mu;
    EXPECT_LT(ratio, 1.08 * expected) << "mu " << mu;
  }
  // Without friction it slips once T2 exceeds T1 by the small cogging of a polygonal thread rolling
  // its vertices over a round shaft (measured 8% at this link length).
  const double frictionless = capstan_slip_ratio(0.0);
  std::printf("mu 0 slip ratio %.4f\n", frictionless);
  EXPECT_LT(frictionless, 1.12);
}

namespace {

struct SlideOff {
  int last_on_jaw = -1;         // step at which a link last touched the jaws
  double final_clearance = 0;   // m, between the thread and the jaws at the end
  double shaft_clearance = 0;   // m, between the thread and the shaft at the end
  long final_contacts = 0;
};

// A thread wound once round the closed jaws (a 9 mm of 15 mm from the hinge), both ends pinned 20 mm
// to either side, and the instrument drawn back along its axis at 20 mm/s after 0.3 s.
SlideOff slide_off_the_jaws(double mu, double speed, int steps) {
  EnvironmentDefinition def;
  def.instruments.push_back(horizontal_instrument(Vec3::Zero()));  // jaws from x = 0 to 15 mm
  def.friction = mu;
  const InstrumentGeometry& g = def.instruments[0].geometry;
  const double r = 0.1e-3, wrap = g.jaw_radius + r + 0.05e-3, pitch = 1.5e-3, x0 = 9e-3, tail = 0.02;
  std::vector<Vec3> path{Vec3(x0, -tail, -wrap)};
  for (int k = 0; k <= 96; ++k) {  // one turn from the bottom, tangent along +y at both ends
    const double a = 2 * std::numbers::pi * k / 96;
    path.push_back(Vec3(x0 + pitch * k / 96, wrap * std::sin(a), -wrap * std::cos(a)));
  }
  path.push_back(Vec3(x0 + pitch, tail, -wrap));
  double length = 0;
  for (std::size_t k = 1; k < path.size(); ++k) length += (path[k] - path[k - 1]).norm();
  const ThreadModel model = nylon(static_cast<int>(length / 1.25e-3) + 1, true);
  Environment env(def, model);
  ThreadState s = make_state_along(model, path);
  Simulator sim(model);
  const int n = model.node_count;
  const Vec3 first = s.position[0], last = s.position[n - 1];
  const double dt = 1e-3;
  TrocarPose pose = def.instruments[0].pose;
  auto clearance = [&](const Segment& part) {
    double d = 1;
    for (int i = 0; i + 1 < n; ++i) d = std::min(d, forces::closest_points(s.position[i], s.position[i + 1], part.a, part.b).distance);
    return d;
  };
  SlideOff out;
  for (int k = 0; k < steps; ++k) {
    if (k >= 300) pose.depth -= speed * dt;
    env.set_instrument_pose(0, pose);
    const ControlNode controls[2] = {pin(0, first), pin(n - 1, last)};
    EXPECT_EQ(env.step(sim, s, controls, dt).status, StepStatus::Ok) << "step " << k;
    const double d = clearance(env.instrument(0).jaw(0));
    // No link inside a jaw (the hard projection keeps its centre line a thread radius out; half of
    // that is allowed for the penalty skin).
    EXPECT_GT(d, g.jaw_radius + 0.5 * r) << "step " << k;
    if (d < g.jaw_radius + 2 * r) out.last_on_jaw = k;
  }
  out.final_clearance = clearance(env.instrument(0).jaw(0)) - g.jaw_radius - r;
  out.shaft_clearance = clearance(env.instrument(0).shaft()) - g.shaft_radius - r;
  out.final_contacts = env.counters().contacts;
  return out;
}

}  // namespace

TEST(Environment, ThreadWrappedOnTheJawsSlidesOffTheTipWhenTheyWithdraw) {
  // The move of an instrument tie: a wrap round the closed jaws, its ends held (pins standing in
  // for the tissue and the other instrument), the instrument drawn back along its axis. The wrap
  // rides on the jaws until their end reaches it and slips off over the tip, never through a jaw,
  // and afterwards nothing touches the instrument.
  const double speed = 0.02;
  // Frictionless, the pinned wrap stays where it is: it leaves when the jaw's end has passed it,
  // 10.5 mm from the hinge (the turn's far end), 4.5 mm of travel, 225 steps after the start of
  // the withdrawal; the turn's thickness and the end cap's round add up to 2 mm (100 steps).
  const SlideOff frictionless = slide_off_the_jaws(0.0, speed, 1300);
  const int passes = 300 + static_cast<int>(4.5e-3 / (speed * 1e-3));
  EXPECT_GT(frictionless.last_on_jaw, passes - 20);
  EXPECT_LT(frictionless.last_on_jaw, passes + 100);
  // With friction (mu 0.3) the jaws drag the wrap back with them (the 20 mm tails give way) before
  // it slips: it comes off later, but it does come off.
  const SlideOff dragged = slide_off_the_jaws(0.3, speed, 1300);
  EXPECT_GT(dragged.last_on_jaw, frictionless.last_on_jaw + 50);
  for (const SlideOff& o : {frictionless, dragged}) {
    EXPECT_GT(o.final_clearance, 0.0);  // off the jaws
    EXPECT_GT(o.shaft_clearance, 0.0);
    EXPECT_EQ(o.final_contacts, 0);
  }
}

namespace {
// Open jaws pointing down at a thread along x at z = 0, which lies 7 mm along the jaws.
InstrumentDefinition jaws_over_thread() {
  InstrumentDefinition tool;
  tool.pose.pivot = Vec3(0, 0, 0.1);
  tool.pose.direction = Vec3(0, 0, -1);
  tool.pose.depth = 0.1 - 7e-3;
  tool.pose.jaw_opening = 1;
  return tool;
}
// Closes the instrument's jaws over the thread in 0.1 s (1 ms steps), the thread's ends held.
void close_jaws(Environment& env, Simulator& sim, ThreadState& s, std::span<const ControlNode> ends, TrocarPose& pose) {
  for (int k = 0; k < 100; ++k) {
    pose.jaw_opening = std::max(0.0, 1 - k / 80.0);
    env.set_instrument_pose(0, pose);
    ASSERT_EQ(env.step(sim, s, ends, 1e-3).status, StepStatus::Ok);
  }
}
}  // namespace

TEST(Environment, GraspFollowsJawsAndReleases) {
  ThreadModel model = nylon(41, false);
  EnvironmentDefinition def;
  const InstrumentDefinition tool = jaws_over_thread();
  def.instruments.push_back(tool);
  Environment env(def, model);
  ThreadState s = make_straight_state(model, Vec3(-0.025, 0, 0), Vec3::UnitX());
  Simulator sim(model);
  const int n = model.node_count;
  const ControlNode ends[2] = {pin(0, s.position[0]), pin(n - 1, s.position[n - 1])};
  TrocarPose pose = tool.pose;
  const double dt = 1e-3;
  close_jaws(env, sim, s, ends, pose);
  if (::testing::Test::HasFatalFailure()) return;
  const int held = env.grasp().instruments[0].grasped_node;
  ASSERT_EQ(held, n / 2);  // the node on the jaws' axis
  const double z_grasped = s.position[held].z();
  for (int k = 0; k < 200; ++k) {  // lift 5 mm in 0.2 s
    pose.depth -= 5e-3 / 200;
    env.set_instrument_pose(0, pose);
    ASSERT_EQ(env.step(sim, s, ends, dt).status, StepStatus::Ok);
  }
  EXPECT_NEAR(s.position[held].z() - z_grasped, 5e-3, 1e-6);  // it followed the jaws exactly (a Pose control)
  // Feedback: the two halves pull the instrument down and not sideways, 2 T sin(angle); the tension
  // T comes from the stretch the 5 mm lift forces on the pinned thread (half length 25 mm).
  const Vec3 f = env.grasp().instruments[0].force;
  const double half = 0.025, stretched = std::hypot(half, 5e-3);
  const double tension = model.stretch_stiffness[0] * model.link_rest_length[0] * (stretched / half - 1);
  EXPECT_LT(f.z(), 0);
  EXPECT_NEAR(f.z(), -2 * tension * 5e-3 / stretched, 0.1 * 2 * tension * 5e-3 / stretched);
  EXPECT_LT(std::abs(f.x()), 0.02 * std::abs(f.z()));
  // Open: released, the node is free again and springs back towards the straight line.
  pose.jaw_opening = 1;
  env.set_instrument_pose(0, pose);
  for (int k = 0; k < 50; ++k) ASSERT_EQ(env.step(sim, s, ends, dt).status, StepStatus::Ok);
  EXPECT_EQ(env.grasp().instruments[0].grasped_node, -1);
  EXPECT_TRUE(env.grasp().controls.empty());
  EXPECT_LT(s.position[held].z(), 2.5e-3);
}

// The thread leaving a grip along a jaw (issue 19): the nodes next to the held one lie inside the
// jaws' envelope by construction, and pushing them out of one jaw fought the stiff link to the held
// node at every sub-step, a cycle that pumped them to metres per second (the surgeon's knot blew up
// that way, docs/robustness.md "The grip's ring"). With jaws_leave_grip_alone, held still, the
// thread comes to rest intact; without it (the default, kept for the single throws' rates) it does
// not: the case the option is for.
TEST(Environment, ThreadLeavingAGripAlongAJawComesToRestWhenTheJawsLeaveTheGripAlone) {
  ThreadMaterial material;
  material.node_count = 61;
  material.length = 0.8e-3 * 60;  // the tie scenes' 0.8 mm links
  ThreadModel model = make_model(material);
  model.terms.self_contact = model.terms.contact_projection = false;
  model.terms.twist = model.terms.twist_coupling = false;
  EnvironmentDefinition def;
  def.jaws_hold_pinched_thread = true;
  const InstrumentDefinition tool = jaws_over_thread();
  def.instruments.push_back(tool);
  for (const bool leave_grip_alone : {false, true}) {
    SCOPED_TRACE(leave_grip_alone ? "jaws_leave_grip_alone" : "the default");
    def.jaws_leave_grip_alone = leave_grip_alone;
    Environment env(def, model);
    ThreadState s = make_straight_state(model, Vec3(-0.024, 0, 0), Vec3::UnitX());
    Simulator sim(model);
    const int n = model.node_count;
    ControlNode ends[2] = {pin(0, s.position[0]), pin(n - 1, s.position[n - 1])};
    TrocarPose pose = tool.pose;
    const double dt = 1e-3;
    close_jaws(env, sim, s, ends, pose);
    if (::testing::Test::HasFatalFailure()) return;
    ASSERT_EQ(env.grasp().instruments[0].grasped_node, n / 2);
    // The far end is carried up beside the closed jaws in 0.4 s, to 2 mm off their axis 6 mm up
    // (the hinge is 7 mm up): the half from the grip runs back along a jaw, inside its skin.
    const Vec3 from = ends[1].position, to(2e-3, 0, 6e-3);
    for (int k = 1; k <= 400; ++k) {
      ends[1].position = from + (k / 400.0) * (to - from);
      ASSERT_EQ(env.step(sim, s, ends, dt).status, StepStatus::Ok) << "t = " << s.time;
    }
    double fastest = 0, strain = 0;
    for (int k = 0; k < 300; ++k) {  // held still for 0.3 s; the last 0.1 s is judged
      ASSERT_EQ(env.step(sim, s, ends, dt).status, StepStatus::Ok) << "t = " << s.time;
      if (k < 200) continue;
      for (int i = 0; i < n; ++i) fastest = std::max(fastest, s.velocity[i].norm());
      for (int i = 0; i + 1 < n; ++i) {
        strain = std::max(strain, (s.position[i + 1] - s.position[i]).norm() / model.link_rest_length[i] - 1);
      }
    }
    if (leave_grip_alone) {
      // At rest: the slowest creep a 0.1 s window of a settling thread shows is far below 1 cm/s;
      // the cycle ran at 3-10 m/s. Intact: no link beyond 3-0 nylon's 1% working strain.
      EXPECT_LT(fastest, 0.01);
      EXPECT_LT(strain, 0.01);
      EXPECT_TRUE(s.parted.empty());
    } else {
      // Measured: torn next to the grip, a node still at 8 cm/s.
      EXPECT_TRUE(!s.parted.empty() || fastest > 0.01) << "fastest " << fastest << " m/s";
    }
  }
}

// A failed tick changes nothing in the world (issue 19): the grasp it made is undone, the thread is
// as before it (the instrument keeps the pose its caller set), and the run goes on bit for bit as
// if it had never been tried.
TEST(Environment, FailedTickLeavesTheWholeWorldAsItWas) {
  ThreadModel model = nylon(41, false);
  EnvironmentDefinition def;
  const InstrumentDefinition tool = jaws_over_thread();
  def.instruments.push_back(tool);
  Environment tried(def, model), twin(def, model);
  ThreadState s = make_straight_state(model, Vec3(-0.025, 0, 0), Vec3::UnitX());
  ThreadState s_twin = s;
  // The failing tick below would tear the jerked link with tear_on_blowup (and then succeed):
  // off, so that the tick fails.
  SimulatorOptions options;
  options.tear_on_blowup = false;
  Simulator sim(model, options), sim_twin(model, options);
  const int n = model.node_count;
  const ControlNode ends[2] = {pin(0, s.position[0]), pin(n - 1, s.position[n - 1])};
  TrocarPose pose = tool.pose;
  auto both = [&](const TrocarPose& p) {
    tried.set_instrument_pose(0, p);
    twin.set_instrument_pose(0, p);
    ASSERT_EQ(tried.step(sim, s, ends, 1e-3).status, StepStatus::Ok);
    ASSERT_EQ(twin.step(sim_twin, s_twin, ends, 1e-3).status, StepStatus::Ok);
  };
  for (int k = 0; k < 40; ++k) {  // the jaws half close
    pose.jaw_opening = 1 - k / 80.0;
    both(pose);
  }
  ASSERT_EQ(tried.grasp().instruments[0].grasped_node, -1);
  // The tick that closes the jaws (they grasp) also jerks one pinned end 30 mm out of line: its
  // link would be stretched 24 times (the blow-up limit is 50%), in every retry.
  const ThreadState before = s;
  TrocarPose closed = pose;
  closed.jaw_opening = 0;
  tried.set_instrument_pose(0, closed);
  const ControlNode jerked[2] = {pin(0, s.position[0] + Vec3(0, 0.03, 0)), ends[1]};
  const StepReport failed = tried.step(sim, s, jerked, 1e-3);
  ASSERT_NE(failed.status, StepStatus::Ok);
  EXPECT_GE(sim.profile().retries, 1);
  EXPECT_EQ(sim.profile().recovered, 0);
  EXPECT_EQ(tried.grasp().instruments[0].grasped_node, -1);  // the grasp it made is undone
  EXPECT_TRUE(tried.grasp().controls.empty());
  for (int i = 0; i < n; ++i) ASSERT_EQ(s.position[i], before.position[i]) << i;
  // From here on the two runs are one: grasp, lift, release, bit for bit.
  pose.jaw_opening = 0;
  for (int k = 0; k < 100; ++k) {
    if (k == 60) {
      ASSERT_EQ(tried.grasp().instruments[0].grasped_node, n / 2);
      EXPECT_GT(s.position[n / 2].z(), 4e-3);  // grasped and lifted
      pose.jaw_opening = 1;
    }
    pose.depth -= k < 60 ? 5e-3 / 60 : 0.0;
    both(pose);
  }
  EXPECT_EQ(tried.grasp().instruments[0].grasped_node, twin.grasp().instruments[0].grasped_node);
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(s.position[i], s_twin.position[i]) << i;
    ASSERT_EQ(s.velocity[i], s_twin.velocity[i]) << i;
  }
}

namespace {

NeedleDefinition test_needle() { return NeedleDefinition{}; }

PadDefinition test_pad() {
  PadDefinition pad;  // top face at z = 0
  pad.centre = Vec3(0, 0, -0.005);
  pad.size = Vec3(0.06, 0.03, 0.01);
  pad.marks = {Vec3(-0.0102835, 0, 0), Vec3(0.0102835, 0, 0)};
  return pad;
}

// Rotation taking the needle's body x-y plane to the world x-z plane.
Eigen::Matrix3d arc_in_xz() {
  Eigen::Matrix3d r;
  r.col(0) = Vec3::UnitX();
  r.col(1) = Vec3::UnitZ();
  r.col(2) = -Vec3::UnitY();
  return r;
}

}  // namespace

TEST(Environment, NeedleFallsAndRestsOnPad) {
  // A limp thread: 3-0 nylon's bending stiffness is enough to hold the swage ~1 mm up as a
  // cantilever (F L^3 / 3 EI with 0.3 mN over 12 mm), which would tilt the needle; the flat rest
  // is the closed form checked here.
  ThreadModel model = nylon(21);
  model.terms.bend = false;
  EnvironmentDefinition def;
  def.pad = test_pad();
  def.needle = test_needle();
  def.needle_start.position = Vec3(0, 0, 0.003);  // flat, 3 mm above the top face
  Environment env(def, model);
  const Vec3 swage = env.needle_swage();
  ThreadState s = make_straight_state(model, swage, Vec3(-1, 0, 0));
  Simulator sim(model);
  double lowest_ever = 1;
  for (int k = 0; k < 800; ++k) {
    const auto rep = env.step(sim, s, {}, 1e-3);
    ASSERT_EQ(rep.status, StepStatus::Ok);
    for (const Vec3& p : env.needle_points()) lowest_ever = std::min(lowest_ever, p.z());
  }
  // At rest on the top face: every sample of the arc one wire radius up (the penalty layer lets it
  // sink by its weight / stiffness, 6e-5 * 9.81 / (33 * 2e3) ~ 10 nm), at rest.
  const double radius = 0.5 * def.needle->wire_diameter;
  for (const Vec3& p : env.needle_points()) EXPECT_NEAR(p.z(), radius, 0.02e-3);
  EXPECT_GT(lowest_ever, 0);  // never through the surface
  EXPECT_LT(env.needle().velocity.norm(), 1e-3);
  EXPECT_LT(env.needle().angular_velocity.norm(), 0.1);
  // The thread followed the swage down and lies on the pad too.
  EXPECT_NEAR(s.position[0].z(), env.needle_swage().z(), 1e-9);
  // The thread rests in its penalty layer: centre line one radius plus the one-radius skin up, less
  // weight / stiffness (nanometres).
  EXPECT_NEAR(s.position[model.node_count - 1].z(), model.diameter, 0.02e-3);
}

TEST(Environment, ClosedJawsPushAFreeNeedleAlongThePad) {
  // A needle lying on the pad, a closed instrument lying across the pad beside it, swept into it
  // at 20 mm/s: the jaw pushes the needle ahead of it instead of passing through the wire.
  ThreadModel model = nylon(21);
  model.terms.bend = false;
  EnvironmentDefinition def;
  def.pad = test_pad();
  def.needle = test_needle();
  def.needle_start.position = Vec3(0, 0, 0.001);
  const InstrumentGeometry geometry;
  double right_edge = -1;
  {
    Environment probe(def, model);
    for (const Vec3& p : probe.needle_points()) right_edge = std::max(right_edge, p.x());
  }
  // Jaws along y, resting on the pad's top face 2 mm to the right of the needle's arc; centred on
  // the arc in y so the sweep meets it.
  const double start_x = right_edge + 0.5 * def.needle->wire_diameter + geometry.jaw_radius + 2e-3;
  def.instruments.push_back(horizontal_instrument(Vec3(start_x, -0.5 * geometry.jaw_length, geometry.jaw_radius), Vec3::UnitY()));
  Environment env(def, model);
  ThreadState s = make_straight_state(model, env.needle_swage(), Vec3(-1, 0, 0));
  Simulator sim(model);
  const double wire = 0.5 * def.needle->wire_diameter, speed = 0.02, dt = 1e-3;
  auto clearance = [&] {
    const Segment jaw = env.instrument(0).jaw(0);
    double d = 1;
    for (const Vec3& p : env.needle_points()) {
      const Vec3 axis = jaw.b - jaw.a;
      const double t = std::clamp((p - jaw.a).dot(axis) / axis.squaredNorm(), 0.0, 1.0);
      d = std::min(d, (p - (jaw.a + t * axis)).norm() - geometry.jaw_radius - wire);
    }
    return d;
  };
  TrocarPose pose = def.instruments[0].pose;
  const Vec3 needle_before = env.needle().position;
  double closest_ever = 1;
  const int steps = 500;  // 0.2 s to settle, then 6 mm of sweep towards -x
  for (int k = 0; k < steps; ++k) {
    if (k >= 200) pose.pivot.x() -= speed * dt;
    env.set_instrument_pose(0, pose);
    ASSERT_EQ(env.step(sim, s, {}, dt).status, StepStatus::Ok) << "step " << k;
    closest_ever = std::min(closest_ever, clearance());
  }
  // Never into the wire by more than the penalty layer's give (the needle's contact stiffness
  // against the push of the thread and friction: a tenth of a millimetre).
  EXPECT_GT(closest_ever, -0.1e-3);
  // Pushed: the jaw travelled 6 mm, 2 mm of it to reach the wire, so the needle moved about 4 mm.
  const double moved = needle_before.x() - env.needle().position.x();
  EXPECT_GT(moved, 3e-3);
  EXPECT_LT(moved, 4.5e-3);
}

TEST(Environment, NeedleHandedFromOneInstrumentToTheOther) {
  // Instrument 0 holds the needle; instrument 1's open jaws come across the middle of the arc
  // (wire along the jaws' width) and close: the needle passes to them. Instrument 0 then opens and
  // instrument 1 carries the needle away.
  ThreadModel model = nylon(21, false);
  EnvironmentDefinition def;
  def.instruments.push_back(horizontal_instrument(Vec3(0.03, 0, 0.02), Vec3::UnitX()));
  def.instruments.push_back(horizontal_instrument(Vec3(-0.03, 0, 0.02), Vec3::UnitX()));
  def.needle = test_needle();
  def.needle_start.position = Vec3(0, 0, 0.02);
  def.needle_start.held_by = 0;
  Environment env(def, model);
  ThreadState s = make_straight_state(model, env.needle_swage(), Vec3(-1, 0, 0));
  Simulator sim(model);
  ASSERT_EQ(env.needle_holder(), 0);
  EXPECT_TRUE(env.grasp().instruments[0].holds_needle);
  // The taker's frame at the arc's middle sample: jaws along the arc plane's normal, width along
  // the wire's tangent, closing across the wire.
  const std::vector<Vec3> arc = env.needle_points();
  const std::size_t mid = arc.size() / 2;
  const Vec3 tangent = (arc[mid + 1] - arc[mid - 1]).normalized();
  const Vec3 normal = (arc[mid + 1] - arc[mid]).cross(arc[mid - 1] - arc[mid]).normalized();
  Eigen::Matrix3d frame;
  frame.col(1) = tangent;
  frame.col(2) = normal;
  frame.col(0) = tangent.cross(normal);
  const double reach = 0.5 * InstrumentGeometry{}.jaw_length;
  const Vec3 take_tip = arc[mid] - reach * normal;
  auto step = [&](double opening1, const Vec3& offset1, double opening0) {
    env.set_instrument_tip_pose(1, take_tip + offset1, frame, opening1);
    TrocarPose holder = def.instruments[0].pose;
    holder.jaw_opening = opening0;
    env.set_instrument_pose(0, holder);
    ASSERT_EQ(env.step(sim, s, {}, 1e-3).status, StepStatus::Ok);
  };
  for (int k = 0; k <= 100; ++k) step(1.0 - k / 100.0, Vec3::Zero(), 0.0);  // close over the wire
  EXPECT_EQ(env.needle_holder(), 1);
  EXPECT_TRUE(env.grasp().instruments[1].holds_needle);
  EXPECT_FALSE(env.grasp().instruments[0].holds_needle);
  for (int k = 0; k <= 50; ++k) step(0.0, Vec3::Zero(), k / 50.0);  // the giver lets go
  const Vec3 before = env.needle().position;
  for (int k = 1; k <= 100; ++k) step(0.0, Vec3(0, 0, 0.01 * k / 100.0), 1.0);  // lift it 10 mm
  EXPECT_EQ(env.needle_holder(), 1);
  EXPECT_NEAR((env.needle().position - before - Vec3(0, 0, 0.01)).norm(), 0, 1e-9);
}

TEST(Environment, NeedleDrivenThroughPadMakesTwoPuncturesAtTheMarks) {
  ThreadModel model = nylon(21);
  EnvironmentDefinition def;
  def.pad = test_pad();
  def.needle = test_needle();
  const NeedleShape shape = make_needle_shape(*def.needle);
  // The arc's circle centre 6 mm above the top face: the tip path crosses z = 0 at
  // x = +-sqrt(rho^2 - 6^2 mm^2), which is where the marks are.
  const Vec3 centre(0, 0, 6e-3);
  const double alpha = shape.arc_angle;
  const Vec3 centre_in_body = shape.samples.front() - shape.radius * Vec3(std::cos(-alpha / 2), std::sin(-alpha / 2), 0);
  auto needle_pose = [&](double tip_angle) {  // tip at polar angle tip_angle about the centre (x-z)
    const Eigen::Matrix3d r = Eigen::AngleAxisd(-(tip_angle - alpha / 2), Vec3::UnitY()).toRotationMatrix() * arc_in_xz();
    Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
    x.linear() = r;
    x.translation() = centre - r * centre_in_body;
    return x;
  };
  const double start_angle = 190 * std::numbers::pi / 180, end_angle = 340 * std::numbers::pi / 180;
  const Eigen::Isometry3d start = needle_pose(start_angle);
  ASSERT_NEAR((start * shape.tip() - centre).norm(), shape.radius, 1e-9);
  // The instrument holds the needle near its swage.
  InstrumentDefinition tool;
  const Vec3 hold = start * shape.samples[4];
  tool.pose.pivot = hold + Vec3(0, 0.05, 0.08);
  tool.pose.direction = (hold - tool.pose.pivot).normalized();
  tool.pose.depth = (hold - tool.pose.pivot).norm();
  def.instruments.push_back(tool);
  def.needle_start.held_by = 0;
  def.needle_start.position = start.translation();
  def.needle_start.orientation = Eigen::Quaterniond(start.linear());
  Environment env(def, model);
  ThreadState s = make_straight_state(model, env.needle_swage(), Vec3(0, 0, 1));
  Simulator sim(model);
  const Eigen::Isometry3d tool_start = env.instrument(0).tip_frame();
  const int steps = 600;
  for (int k = 1; k <= steps; ++k) {
    // Turn the instrument about the arc's axis: the needle, carried rigidly, follows its own arc.
    const double turn = (end_angle - start_angle) * k / steps;
    const Eigen::Isometry3d about = Eigen::Translation3d(centre) * Eigen::AngleAxisd(-turn, Vec3::UnitY()) *
                                    Eigen::Translation3d(-centre);
    const Eigen::Isometry3d tip = about * tool_start;
    env.set_instrument_tip_pose(0, tip.translation(), tip.linear(), 0);
    ASSERT_EQ(env.step(sim, s, {}, 1e-3).status, StepStatus::Ok);
  }
  ASSERT_EQ(env.needle_holder(), 0);
  const auto& p = env.punctures();
  ASSERT_EQ(p.size(), 2u);
  const double x = std::sqrt(shape.radius * shape.radius - 36e-6);
  // The tip moves rho * 0.25 deg = 0.05 mm per step; the crossing is interpolated on that chord.
  EXPECT_TRUE(p[0].entry);
  EXPECT_NEAR(p[0].position.x(), -x, 0.02e-3);
  EXPECT_NEAR(p[0].position.z(), 0, 1e-12);
  EXPECT_EQ(p[0].normal, Vec3::UnitZ());
  EXPECT_FALSE(p[1].entry);
  EXPECT_NEAR(p[1].position.x(), x, 0.02e-3);
  EXPECT_NEAR(p[1].position.z(), 0, 1e-12);
  EXPECT_EQ(p[0].nearest_mark, 0);
  EXPECT_EQ(p[1].nearest_mark, 1);
  EXPECT_LT(p[0].mark_distance_mm, 0.05);
  EXPECT_LT(p[1].mark_distance_mm, 0.05);
  // The tip is out but the swage (135 degrees behind it, at 205) has not reached the entry (at
  // 210 degrees): the thread runs through neither puncture yet.
  EXPECT_FALSE(p[0].holds_thread);
  EXPECT_FALSE(p[1].holds_thread);
  // Drive on: the swage enters (the entry takes the thread), passes under the pad and comes out of
  // the exit at 330 degrees (the exit takes it only then).
  auto drive = [&](double from, double to, int count) {
    for (int k = 1; k <= count; ++k) {
      const double turn = (from - start_angle) + (to - from) * k / count;
      const Eigen::Isometry3d about = Eigen::Translation3d(centre) * Eigen::AngleAxisd(-turn, Vec3::UnitY()) *
                                      Eigen::Translation3d(-centre);
      const Eigen::Isometry3d tip = about * tool_start;
      env.set_instrument_tip_pose(0, tip.translation(), tip.linear(), 0);
      ASSERT_EQ(env.step(sim, s, {}, 1e-3).status, StepStatus::Ok) << "turn " << turn;
    }
  };
  const double degree = std::numbers::pi / 180;
  drive(end_angle, (135 + 250) * degree, 200);  // swage at 250 degrees: inside the pad
  EXPECT_TRUE(env.punctures()[0].holds_thread);
  EXPECT_FALSE(env.punctures()[1].holds_thread);
  drive((135 + 250) * degree, (135 + 345) * degree, 400);  // swage at 345 degrees: out of the exit
  EXPECT_TRUE(env.punctures()[0].holds_thread);
  EXPECT_TRUE(env.punctures()[1].holds_thread);
  ASSERT_EQ(env.punctures().size(), 2u);  // the swage's own crossings make no new punctures
}

TEST(Environment, ThreadSlidesThroughPunctureAgainstItsDrag) {
  ThreadModel model = nylon(41, false);
  EnvironmentDefinition def;
  PunctureDefinition ring;  // a puncture at the origin, axis z (no pad needed for the ring itself)
  def.stitch.push_back(ring);
  def.puncture_drag = 0.05;
  Environment env(def, model);
  ThreadState s = make_straight_state(model, Vec3(0, 0, 0.025), Vec3(0, 0, -1));
  Simulator sim(model);
  const int n = model.node_count;
  const double tension = 0.2, speed = 0.01, dt = 1e-3;
  Vec3 top = s.position[0];
  double pull_sum = 0;
  int samples = 0;
  for (int k = 0; k < 1000; ++k) {  // pull the top end up at 10 mm/s for 1 s
    top.z() += speed * dt;
    const ControlNode controls[2] = {pin(0, top), force_control(n - 1, Vec3(0, 0, -tension))};
    ASSERT_EQ(env.step(sim, s, controls, dt).status, StepStatus::Ok);
    if (k >= 300) {
      pull_sum += -sim.control_forces()[0].z();
      ++samples;
    }
  }
  // The thread slid 10 mm through the ring (the node that was 10 mm below it is now at it).
  EXPECT_NEAR(s.position[n - 1].z(), 0.025 - model.total_length() + 0.01, 0.2e-3);
  // The hand pulls the hanging tension plus the drag of the puncture (the thread is straight, so
  // the ring's lateral force and its share of Coulomb friction are nil), within the 5% that the
  // regularised friction (2 mm/s against 10 mm/s) removes from the drag.
  const double pull = pull_sum / samples;
  EXPECT_NEAR(pull, tension + def.puncture_drag, 0.005);
  EXPECT_GT(pull, tension + 0.9 * def.puncture_drag);
  // The thread stays on the ring's axis.
  for (const Vec3& p : s.position) EXPECT_LT(std::hypot(p.x(), p.y()), 1e-6);
}

TEST(Environment, ThreadDrawnRoundAPunctureFeelsCoulombFrictionOfTheRingForce) {
  // A thread through a puncture turns a right angle there: it comes in along -z under a hanging
  // force T and is drawn out along +x. In steady sliding the ring's force balances both straight
  // parts, |F| = sqrt(T^2 + P^2), so the pull is P = P0 + f (mu sqrt(T^2 + P^2) + drag), where f =
  // v / sqrt(v^2 + eps^2) is the regularised friction's share at the drawing speed and P0 the pull
  // with a frictionless puncture: T plus the thread's own damping as the bend travels along it
  // (viscous: it doubles with the speed, so it is measured, not assumed).
  const ThreadModel model = nylon(49, false);
  const int n = model.node_count, corner = 24;
  const double hanging = 0.2, speed = 0.01, dt = 1e-3;
  struct Outcome {
    double pull = 0;
    double nearest = 1;
    Vec3 end = Vec3::Zero();
  };
  auto draw = [&](double mu, double drag) {
    EnvironmentDefinition def;
    def.stitch.push_back(PunctureDefinition{});  // at the origin
    def.puncture_friction = mu;
    def.puncture_drag = drag;
    Environment env(def, model);
    ThreadState s = make_straight_state(model, Vec3(0.03, 0, 0), Vec3(-1, 0, 0));
    for (int i = corner; i < n; ++i) s.position[i] = Vec3(0, 0, -model.link_rest_length[0] * (i - corner));
    Simulator sim(model);
    Vec3 end = s.position[0];
    Outcome out;
    int samples = 0;
    for (int k = 0; k < 1000; ++k) {
      end.x() += speed * dt;
      const ControlNode controls[2] = {pin(0, end), force_control(n - 1, Vec3(0, 0, -hanging))};
      EXPECT_EQ(env.step(sim, s, controls, dt).status, StepStatus::Ok) << "step " << k;
      if (k >= 400) {
        out.pull += -sim.control_forces()[0].x();
        ++samples;
      }
    }
    out.pull /= samples;
    out.end = s.position[n - 1];
    for (int i = 0; i + 1 < n; ++i) {
      const Vec3 d = s.position[i + 1] - s.position[i];
      const double t = std::clamp(-s.position[i].dot(d) / d.squaredNorm(), 0.0, 1.0);
      out.nearest = std::min(out.nearest, (s.position[i] + t * d).norm());
    }
    return out;
  };
  const double mu = 0.3, drag = 0.02;
  const Outcome frictionless = draw(0, 0), held = draw(mu, drag);
  // The frictionless pull is the hanging force plus a small viscous part (a tenth of it here).
  EXPECT_GT(frictionless.pull, hanging);
  EXPECT_LT(frictionless.pull, 1.15 * hanging);
  const double share = speed / std::hypot(speed, EnvironmentDefinition{}.friction_smoothing);
  double expected = frictionless.pull;
  for (int it = 0; it < 50; ++it) expected = frictionless.pull + share * (mu * std::hypot(hanging, expected) + drag);
  // 3%: the straight parts are not exactly along the axes near the corner (bending rounds it over
  // about a millimetre), which changes |F| by a few per cent of the friction term.
  EXPECT_NEAR(held.pull, expected, 0.03 * expected);
  // The thread slid, not stretched: 10 mm went through the ring, and it is still at the ring.
  for (const Outcome& o : {frictionless, held}) {
    EXPECT_NEAR(o.end.z(), -model.link_rest_length[0] * (n - 1 - corner) + 0.01, 0.5e-3);
    EXPECT_LT(o.nearest, 0.1e-3);
  }
}

TEST(Environment, ThreadDrawnRightThroughAStitchLeavesBothPunctures) {
  // Two punctures 10 mm apart on a straight thread; its short end is drawn through both and out:
  // each ring lets go when the thread's end reaches it, and the pull falls to nothing.
  ThreadModel model = nylon(33, false);
  EnvironmentDefinition def;
  PunctureDefinition a, b;
  a.position = Vec3(0, 0, 0);
  b.position = Vec3(0.01, 0, 0);
  def.stitch = {a, b};
  Environment env(def, model);
  const int n = model.node_count;
  ThreadState s = make_straight_state(model, Vec3(0.03, 0, 0), Vec3(-1, 0, 0));  // end 10 mm past a
  Simulator sim(model);
  Vec3 end = s.position[0];
  const double speed = 0.02, dt = 1e-3;
  double last_pull = 1;
  for (int k = 0; k < 1500; ++k) {  // 30 mm drawn: the end passes both rings
    end.x() += speed * dt;
    const ControlNode controls[1] = {pin(0, end)};
    ASSERT_EQ(env.step(sim, s, controls, dt).status, StepStatus::Ok) << "step " << k;
    last_pull = sim.control_forces()[0].norm();
  }
  EXPECT_GT(s.position[n - 1].x(), 0.01 + model.diameter);  // the end is out of the second ring
  EXPECT_LT(last_pull, 1e-3);                                // nothing holds it any more
  for (int i = 0; i + 1 < n; ++i) {
    EXPECT_NEAR((s.position[i + 1] - s.position[i]).norm(), model.link_rest_length[i], 1e-2 * model.link_rest_length[i]);
  }
}

TEST(Environment, StitchAcrossTheSlitClosesItAsItsTensionRises) {
  // A straight stitch through two punctures either side of the slit, its tails pulled apart by T:
  // the thread in the tissue carries T (a straight thread presses on no ring, so only the drag,
  // which is static here, could take some), and the slit's gap is opening x (1 - T / closing).
  ThreadModel model = nylon(41, false);
  EnvironmentDefinition def;
  PadDefinition pad;
  pad.slit_start = Vec3(0, -0.01, 0);
  pad.slit_end = Vec3(0, 0.01, 0);
  pad.slit_opening = 2e-3;
  pad.slit_closing_force = 1.0;
  def.pad = pad;
  PunctureDefinition entry, exit;
  entry.position = Vec3(-0.005, 0, 0);
  exit.position = Vec3(0.005, 0, 0);
  exit.entry = false;
  def.stitch = {entry, exit};
  const int n = model.node_count;
  for (double tension : {0.0, 0.3, 0.6, 1.5}) {
    Environment env(def, model);
    ThreadState s = make_straight_state(model, Vec3(-0.025, 0, -0.0003), Vec3::UnitX());
    Simulator sim(model);
    for (int k = 0; k < 400; ++k) {
      const ControlNode controls[2] = {force_control(0, Vec3(-tension, 0, 0)), force_control(n - 1, Vec3(tension, 0, 0))};
      ASSERT_EQ(env.step(sim, s, controls, 1e-3).status, StepStatus::Ok);
    }
    const double expected = pad.slit_opening * std::max(0.0, 1 - tension / pad.slit_closing_force);
    // 3% of the opening: the tension in the tissue differs from T by the inertia of a thread still
    // settling and by whatever static drag the rings keep.
    EXPECT_NEAR(env.pad().slit_gap, expected, 0.03 * pad.slit_opening) << "T " << tension;
    EXPECT_NEAR(env.pad().slit_tension, tension, 0.03 + 0.02 * tension) << "T " << tension;
  }
  // Both punctures on one side of the slit: no stitch crosses it, nothing is measured.
  def.pad->slit_start = Vec3(0.01, -0.01, 0);
  def.pad->slit_end = Vec3(0.01, 0.01, 0);
  Environment env(def, model);
  ThreadState s = make_straight_state(model, Vec3(-0.025, 0, -0.0003), Vec3::UnitX());
  Simulator sim(model);
  ASSERT_EQ(env.step(sim, s, {}, 1e-3).status, StepStatus::Ok);
  EXPECT_LT(env.pad().slit_gap, 0);
}

TEST(Environment, FastInstrumentSweepDoesNotPassThroughThread) {
  for (double speed : {0.5, 2.0}) {
    ThreadModel model = nylon(49, false);
    EnvironmentDefinition def;
    InstrumentDefinition tool;  // closed, vertical jaws crossing the thread's line
    tool.pose.pivot = Vec3(0, -0.01, 0.1);
    tool.pose.direction = Vec3(0, 0, -1);
    tool.pose.depth = 0.1 - 5e-3;
    def.instruments.push_back(tool);
    Environment env(def, model);
    ThreadState s = make_straight_state(model, Vec3(-0.03, 0, 0), Vec3::UnitX());
    Simulator sim(model);
    const double dt = 1e-3, travel = 0.02;
    TrocarPose pose = tool.pose;
    const int steps = static_cast<int>(std::ceil(travel / (speed * dt)));
    for (int k = 0; k < steps + 20; ++k) {
      if (k < steps) pose.pivot.y() += speed * dt;
      env.set_instrument_pose(0, pose);
      ASSERT_EQ(env.step(sim, s, {}, dt).status, StepStatus::Ok);
      // Every node near the jaw stays on the +y side of the jaw (it is pushed, not jumped).
      for (const Vec3& p : s.position) {
        if (std::abs(p.x()) < 1.5e-3) { EXPECT_GT(p.y(), pose.pivot.y()) << "speed " << speed << " step " << k; }
      }
    }
    EXPECT_GT(s.position[model.node_count / 2].y(), 0.009) << speed;  // carried along 1 cm
  }
}

TEST(Environment, PadPulledTooHardIsAvulsed) {
  // The thread runs straight down through a puncture in the top face into the pad, and is pulled
  // out upwards at 10 mm/s: the pad feels the puncture's drag (and nothing sideways, the thread
  // being straight). Avulsion when the drag exceeds the threshold.
  for (double drag : {0.5, 2.0}) {
    ThreadModel model = nylon(41, false);
    EnvironmentDefinition def;
    def.pad = test_pad();
    def.pad->avulsion_force = 1.5;
    def.puncture_drag = drag;
    PunctureDefinition ring;
    ring.position = Vec3(0, 0, 0);
    def.stitch = {ring};
    Environment env(def, model);
    ThreadState s = make_straight_state(model, Vec3(0, 0, 0.045), Vec3(0, 0, -1));  // 5 mm in the pad
    Simulator sim(model);
    Vec3 top = s.position[0];
    for (int k = 0; k < 300; ++k) {
      top.z() += 0.01 * 1e-3;
      const ControlNode controls[1] = {pin(0, top)};
      ASSERT_EQ(env.step(sim, s, controls, 1e-3).status, StepStatus::Ok);
    }
    // Drag less the regularisation's 2% at 10 mm/s against eps = 2 mm/s.
    EXPECT_NEAR(env.pad().pull.z(), drag, 0.05 * drag) << drag;
    EXPECT_NEAR(std::hypot(env.pad().pull.x(), env.pad().pull.y()), 0, 1e-3 * drag) << drag;
    EXPECT_EQ(env.pad().avulsed, drag > 1.5) << drag;
  }
}
