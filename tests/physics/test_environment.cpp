// Environment tests (issue 4): contact and friction against instruments, grasping, the needle on
// the pad, punctures, sliding through a puncture, no tunnelling, avulsion.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "lapknot/physics/environment.hpp"

using namespace lapknot::physics;

namespace {

ThreadModel nylon(int nodes, bool gravity = true) {
  ThreadMaterial m;
  m.node_count = nodes;
  m.length = 1.25e-3 * (nodes - 1);
  ThreadModel model = make_model(m);
  model.terms.self_contact = model.terms.contact_projection = false;
  model.terms.twist = model.terms.twist_coupling = false;
  model.terms.gravity = gravity;
  return model;
}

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
