// Friction between touching links (ThreadModel::self_friction; Simulator::stage_friction).
//
// The closed form is the capstan equation: a thread drawn over a fixed cylinder through a wrap
// angle theta needs T2 = T1 exp(mu theta) on the drawn end to lift a load T1 on the other, and
// lowers it with T2 = T1 exp(-mu theta). Here the cylinder is another part of the same thread
// (pinned straight along x), the drape hangs over it in the y-z plane (theta = pi), a force holds
// the drape's free end and the pinned end of the other strand is drawn down or let up slowly.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <numbers>

#include <nlohmann/json.hpp>

#include "lapknot/physics/simulator.hpp"
#include "physics_scenes.hpp"

using namespace lapknot::physics;
using namespace lapknot::physics::testing;

namespace {

constexpr double kDiameter = 1e-3;  // m: a thick thread, so that the wrap spans many links
constexpr double kLink = 0.2e-3;    // m
constexpr double kHang = 6e-3;      // m, each hanging strand
constexpr double kStrandNodeMass = 1e-3;  // kg: heavy strands slide slowly enough to follow
constexpr double kWrapNodeMass = 1e-6;    // kg: the capstan equation is for a massless wrap

// Node 0 is the end of the -y strand; the drape goes up, half a turn over the rod (centre on the
// x axis, in the y-z plane) and down the +y strand to its end, node `end`; one link with no
// stiffness at all (so that both ends hang free) leads to the rod, pinned along x through the origin.
struct Drape {
  ThreadModel model;
  ThreadState state;
  int end = 0;        // the +y strand's end
  int rod_first = 0;  // first pinned rod node (the rod runs to the last node)
  double strand_mass[2] = {0, 0};  // kg: the -y and the +y strand
};

Drape make_drape(double mu) {
  std::vector<Vec3> x;
  const double r = kDiameter * 1.02;  // the drape's centre line just off the rod's surface
  const int hang = static_cast<int>(std::lround(kHang / kLink));
  for (int k = 0; k < hang; ++k) x.emplace_back(0, -r, -kHang + k * kLink);
  const int first_wrap = static_cast<int>(x.size());
  const int wrap = static_cast<int>(std::ceil(std::numbers::pi * r / kLink));
  for (int k = 0; k <= wrap; ++k) {
    const double a = std::numbers::pi * (1 - static_cast<double>(k) / wrap);
    x.emplace_back(0, r * std::cos(a), r * std::sin(a));
  }
  const int last_wrap = static_cast<int>(x.size()) - 1;
  for (int k = 1; k <= hang; ++k) x.emplace_back(0, r, -k * kLink);
  Drape d;
  d.end = static_cast<int>(x.size()) - 1;
  d.rod_first = static_cast<int>(x.size());
  const int rod = 40;
  for (int k = 0; k <= rod; ++k) x.emplace_back(-4e-3 + k * 8e-3 / rod, 0, -2e-3 + 0 * k);
  for (int k = 0; k <= rod; ++k) x[d.rod_first + k].z() = 0;
  SpringConstants s;
  s.node_count = static_cast<int>(x.size());
  s.link_rest_length = kLink;
  s.node_mass = kStrandNodeMass;
  s.node_inertia = 1e-10;
  s.stretch_stiffness = 1e6;
  s.bend_stiffness = 1e-8;  // nearly limp: the capstan equation is for a perfectly flexible thread
  s.torsion_stiffness = 1e-8;
  s.twist_coupling_stiffness = 0;
  s.diameter = kDiameter;
  s.contact_strength = 0.02;
  s.self_friction = mu;
  d.model = make_model(s);
  d.model.terms.gravity = false;
  d.model.terms.damping = false;
  for (int i = 0; i + 1 < s.node_count; ++i) d.model.link_rest_length[i] = (x[i + 1] - x[i]).norm();
  // The link to the rod carries nothing.
  d.model.stretch_stiffness[d.end] = 0;
  d.model.torsion_stiffness[d.end] = 0;
  d.model.bend_stiffness[d.end] = d.model.bend_stiffness[d.end + 1] = 0;
  for (int i = first_wrap; i <= last_wrap; ++i) d.model.node_mass[i] = kWrapNodeMass;
  d.model.node_mass[0] = d.model.node_mass[d.end] = kStrandNodeMass;
  for (int i = 0; i < first_wrap; ++i) d.strand_mass[0] += d.model.node_mass[i];
  for (int i = last_wrap + 1; i <= d.end; ++i) d.strand_mass[1] += d.model.node_mass[i];
  d.state = make_straight_state(d.model, Vec3::Zero(), Vec3::UnitX());
  d.state.position = x;
  return d;
}

// Hangs w_minus on the -y end and w_plus on the +y end for `seconds`; returns how far the -y end rose.
double rise(double mu, double w_minus, double w_plus, double seconds, const Drape** out = nullptr,
            const SimulatorOptions& options = {}) {
  static Drape d;
  d = make_drape(mu);
  std::vector<ControlNode> controls;
  for (int i = d.rod_first; i < d.model.node_count; ++i) controls.push_back(pin(i, d.state.position[i]));
  for (const auto& [node, w] : {std::pair{0, w_minus}, std::pair{d.end, w_plus}}) {
    ControlNode load;
    load.node = node;
    load.kind = ControlNode::Kind::Force;
    load.force = Vec3(0, 0, -w);
    controls.push_back(load);
  }
  Simulator sim(d.model, options);
  const double start = d.state.position[0].z();
  const int steps = static_cast<int>(std::lround(seconds / 1e-3));
  for (int k = 0; k < steps; ++k) {
    const StepReport report = sim.step(d.state, controls, 1e-3);
    EXPECT_EQ(report.status, StepStatus::Ok) << "step " << k << " " << report.stage << " node " << report.node;
    if (report.status != StepStatus::Ok) break;
  }
  if (out) *out = &d;
  return d.state.position[0].z() - start;
}

}  // namespace

// Static friction: the drape holds while the ratio of its loads stays within exp(mu pi) (3.51 for
// mu = 0.4, 1.87 for 0.2) and slides once it is exceeded; "holds" is measured against the same
// drape without friction, which runs.
TEST(SelfFriction, ADrapeOverAPinnedPartOfItselfHoldsWithinTheCapstanLimit) {
  const double w = 0.2, t = 0.02;
  const double free_run = rise(0.0, w, 2 * w, t);
  EXPECT_GT(free_run, 0.5e-3);
  // Within the limit: still to within 10% of the frictionless run, either way round (what moves,
  // about 30 um, is the drape settling into the contact under its load, not slip).
  EXPECT_LT(std::abs(rise(0.4, w, 2 * w, t)), 0.1 * free_run);
  EXPECT_LT(std::abs(rise(0.4, 2 * w, w, t)), 0.1 * free_run);
  EXPECT_LT(std::abs(rise(0.2, w, 1.5 * w, t)), 0.1 * free_run);
  // Past it: the heavier side falls.
  EXPECT_GT(rise(0.4, w, 5 * w, t), 0.25 * free_run);
  EXPECT_GT(rise(0.2, w, 2.5 * w, t), 0.25 * free_run);
  EXPECT_LT(rise(0.2, 2.5 * w, w, t), -0.25 * free_run);
}

// Kinetic friction: sliding, the tension grows by exp(mu pi) across the wrap, so a heavier load
// lifts a lighter one more slowly the larger mu; the slide distance falls as the closed form
// a = (w_plus - w_minus e) / (m_plus + m_minus e), e = exp(mu pi), says it should, relative to the
// frictionless slide (the absolute distance is short of the closed form even without friction:
// implicit Euler damps the small bumps of a polygonal drape passing over the rod's links; see
// docs/physics.md).
TEST(SelfFriction, SlidingSlowsWithFrictionAsTheCapstanEquationOrdersIt) {
  const double w = 0.2, t = 0.02;
  const double d0 = rise(0.0, w, 5 * w, t), d2 = rise(0.2, w, 5 * w, t), d4 = rise(0.4, w, 5 * w, t);
  EXPECT_GT(d0, d2);
  EXPECT_GT(d2, d4);
  EXPECT_GT(d4, 0);
}

// Friction runs after the solve on the step's own factorised matrix. With Newton iterations the
// refinement re-assembles that matrix at its last iterate; friction must not answer impulses
// through an assembled but unfactorised matrix (it did: the drape then slid through its contact).
TEST(SelfFriction, TheDrapeHoldsTheSameWithNewtonIterations) {
  const double w = 0.2, t = 0.02;
  SimulatorOptions newton;
  newton.newton_iterations = 2;
  const double free_run = rise(0.0, w, 2 * w, t, nullptr, newton);
  EXPECT_GT(free_run, 0.5e-3);
  // The same 10% bounds as with the linearised step (the drape settling, not slip).
  EXPECT_LT(std::abs(rise(0.4, w, 2 * w, t, nullptr, newton)), 0.1 * free_run);
  EXPECT_LT(std::abs(rise(0.4, 2 * w, w, t, nullptr, newton)), 0.1 * free_run);
  EXPECT_GT(rise(0.4, w, 5 * w, t, nullptr, newton), 0.25 * free_run);
}

namespace {

// The bundled scene data/scenes/overhand-tighten.json rebuilt here from its own points (3-0 nylon,
// 1.25 mm links; both ends drawn 70 mm apart each along the scene's keyframe offsets over 0.28 s,
// with the scene runner's rest-to-rest Hermite ramp), its two straight tails lengthened by
// `extra_tail` each. Returns the final state; *out_sim (valid until the next call) keeps the last
// step's contacts and control forces.
struct PulledOverhand {
  ThreadModel model;
  ThreadState state;
};

PulledOverhand pull_bundled_overhand(double mu, double extra_tail, Simulator** out_sim = nullptr) {
  std::ifstream file(std::string(LAPKNOT_SOURCE_DIR) + "/data/scenes/overhand-tighten.json");
  const nlohmann::json scene = nlohmann::json::parse(file);
  std::vector<Vec3> points;
  for (const auto& p : scene.at("shape").at("points")) {
    points.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  }
  const auto lengthen = [&](std::size_t end, std::size_t inner) {
    points[end] += extra_tail * (points[end] - points[inner]).normalized();
  };
  lengthen(0, 1);
  lengthen(points.size() - 1, points.size() - 2);
  const double bundled_length = scene.at("thread").at("material").at("length").get<double>();
  const int bundled_nodes = scene.at("thread").at("material").at("nodes").get<int>();
  const double link = bundled_length / (bundled_nodes - 1);
  PulledOverhand run;
  const double length = bundled_length + 2 * extra_tail;
  run.model = make_model(nylon(length, static_cast<int>(std::lround(length / link)) + 1));
  run.model.self_friction = mu;
  run.model.terms.twist = run.model.terms.twist_coupling = false;  // as the scene runner: no torsion driven
  run.state = make_state_along(run.model, points);
  const int last = run.model.node_count - 1;
  const auto& offsets = scene.at("controls");
  auto offset_of = [&](int k) {
    const auto& o = offsets[k].at("keyframes")[1].at("offset");
    return Vec3(o[0].get<double>(), o[1].get<double>(), o[2].get<double>());
  };
  const Vec3 start[2] = {run.state.position[0], run.state.position[last]};
  const Vec3 offset[2] = {offset_of(0), offset_of(1)};
  std::vector<ControlNode> controls = {pin(0, start[0]), pin(last, start[1])};
  static std::unique_ptr<Simulator> sim;
  sim = std::make_unique<Simulator>(run.model);
  const double dt = 1e-3, ramp = 0.28;
  for (int k = 1; k <= 300; ++k) {
    const double u = std::min(1.0, k * dt / ramp), w = u * u * (3 - 2 * u);
    for (int e = 0; e < 2; ++e) controls[e].position = start[e] + w * offset[e];
    const StepReport report = sim->step(run.state, controls, dt);
    EXPECT_EQ(report.status, StepStatus::Ok) << "step " << k << " " << report.stage << " node " << report.node;
    if (report.status != StepStatus::Ok) break;
  }
  if (out_sim) *out_sim = sim.get();
  return run;
}

}  // namespace

// Why the bundled overhand-tighten scene comes apart with friction on (docs/physics.md,
// "Self-friction"): not friction. Released from its loose shape (1.7e-4 J of bending stored) the
// knot's 134 mm loop springs about at up to 5 m/s (the ends move at 0.25 m/s) and at t = 0.037-0.041
// s swings round the tip of end 0, whose tail is only 30 mm long. Whether it clears the tip is a
// near thing: with mu = 0 at the nominal speed it passes 5.8 mm from the tail's continuation; with
// mu = 0 and the ends pulled 5 times slower, or with mu = 0.1-0.4, it crosses that continuation
// 2-10 mm beyond the control node, and no link ever passes through another (checked at every
// sub-step). Nothing models the instrument holding the end, so the loop slips off it and the knot
// is gone. With each tail 30 mm longer the loop cannot reach a tip, and the knot tightens with
// friction as without.
TEST(SelfFriction, AnOverhandWhoseLoopCannotReachAFreeTipTightensWithFriction) {
  Simulator* sim = nullptr;
  pull_bundled_overhand(0.2, 0.03, &sim);
  // Still knotted: a tightened overhand holds links in contact (9 here, 10 without friction; the
  // bundled scene with mu = 0.2, its loop slipped off end 0, ends with none), and the ends feel it:
  // 34 mN on end 0 (18 mN without friction), where the pulled-out thread, slack between the ends,
  // has 2 mN.
  EXPECT_GT(sim->contacts().size(), 4u);
  EXPECT_GT(sim->control_forces()[0].norm(), 0.01);
}
