// Extreme cases (issue 8): each one either stays stable and physical, or stops with a clear
// status, and never leaves NaN in the state. The outcome asserted for each case is the one the
// simulator gives today, checked by hand; where it is a stop, the test says why that is honest.
//
// Durations are short (tens to hundreds of steps) so that the file stays within seconds in Release
// and a couple of minutes under ASan; the long variants run when LAPKNOT_LONG_TESTS is set.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>

#include "lapknot/physics/simulator.hpp"
// After the simulator header: crossing_check.hpp uses its Vec3.
#include "crossing_check.hpp"
#include "physics_scenes.hpp"

using namespace lapknot::physics;
using namespace lapknot::physics::testing;

namespace {

bool long_tests() { return std::getenv("LAPKNOT_LONG_TESTS") != nullptr; }

bool all_finite(const ThreadState& s) {
  for (std::size_t i = 0; i < s.position.size(); ++i)
    if (!s.position[i].allFinite() || !s.velocity[i].allFinite() || !std::isfinite(s.torsion[i]) ||
        !std::isfinite(s.torsion_rate[i]))
      return false;
  return true;
}

// What a run of an extreme case saw.
struct Outcome {
  int ok_steps = 0;
  StepReport first_failure;  // status Ok when none
  int failed_steps = 0;
  bool finite = true;        // the state was finite after every step, failed or not
  double max_strain = 0;     // over the Ok steps
  double min_gap = 1e9;      // m, over the Ok steps
  bool passed_through = false;
  bool restored = true;      // every failed step left the state exactly as it was before it
};

// Runs `steps` steps; update(k, controls) sets the controls of step k. Keeps going after a failed
// step (the state is restored to the step's start) to show that a caller can continue.
Outcome run_case(Simulator& sim, ThreadState& state, std::vector<ControlNode>& controls, double dt, int steps,
                 const std::function<void(int, std::vector<ControlNode>&)>& update = {}, bool check_crossings = false) {
  Outcome out;
  std::vector<Vec3> before, previous;
  long retries_seen = sim.profile().retries;
  if (check_crossings) {
    // Checked between consecutive accepted sub-steps (a whole step's straight-line interpolation is
    // not the motion the thread made); a retried step starts again from the step's start.
    sim.set_substep_observer([&](const ThreadState& s) {
      if (sim.profile().retries != retries_seen) retries_seen = sim.profile().retries, previous = before;
      if (find_pass_through(previous, s.position).found()) out.passed_through = true;
      previous = s.position;
    });
  }
  for (int k = 0; k < steps; ++k) {
    if (update) update(k, controls);
    before = previous = state.position;
    const StepReport report = sim.step(state, controls, dt);
    out.finite = out.finite && all_finite(state);
    if (report.status != StepStatus::Ok) {
      if (out.failed_steps++ == 0) out.first_failure = report;
      out.restored = out.restored && state.position == before;
      continue;
    }
    ++out.ok_steps;
    out.max_strain = std::max(out.max_strain, sim.max_strain());
    out.min_gap = std::min(out.min_gap, sim.min_link_distance());
  }
  sim.set_substep_observer({});
  return out;
}

SimulatorOptions explicit_options(bool auto_substeps) {
  SimulatorOptions options;
  options.integrator = Integrator::SemiImplicitEuler;
  options.explicit_auto_substeps = auto_substeps;
  return options;
}

std::vector<Vec3> knot_line() { return overhand_polyline(0.005, 0.03); }

ThreadModel knot_model(int nodes) {
  ThreadMaterial material = nylon(polyline_length(knot_line()), nodes);
  return make_model(material);
}

}  // namespace

TEST(Extreme, EndYankedAlongTheThreadAtTenMetresPerSecondWithSelfContact) {
  // The held end of a hanging thread is driven straight up at 10 m/s (1 cm per 1 ms step, eight
  // links) for 10 ms: the thread is thrown up after it, then falls and crumples onto itself.
  // Outcome: every step Ok (adaptive sub-steps split the fast ones), strain stays small because the
  // pull is along the thread only while the end accelerates, and no link passes through another.
  ThreadModel model = make_model(nylon(0.15, 120));
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(0, 0, -1));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  const int steps = long_tests() ? 400 : 60;
  const Outcome out = run_case(sim, state, controls, 1e-3, steps, [](int k, std::vector<ControlNode>& c) {
    c[0].position = Vec3(0, 0, 10.0 * 1e-3 * std::min(k + 1, 10));
  }, true);
  EXPECT_TRUE(out.finite);
  EXPECT_EQ(out.failed_steps, 0) << to_string(out.first_failure.status) << " at " << out.first_failure.stage;
  // The end's jump is taken up by the whole thread: the linearised step leaves the links next to the
  // end at most a few percent long for one step (below the 50% blow-up threshold by far).
  EXPECT_LT(out.max_strain, 0.05);
  EXPECT_FALSE(out.passed_through);
}

namespace {

// An overhand knot in real 3-0 nylon pulled tight by its two pinned ends at 0.5 m/s until it jams
// (the end force passes 2 N). Returns the number of steps taken (400: never jammed).
int tighten_knot(Simulator& sim, ThreadState& state, std::vector<ControlNode>& controls, const Vec3& a, const Vec3& b,
                 double& pulled) {
  const Vec3 apart = (a - b).normalized();
  int steps = 0;
  for (; steps < 400 && (sim.control_forces().empty() || sim.control_forces()[0].norm() < 2.0); ++steps) {
    pulled += 0.5e-3;
    controls[0].position = a + apart * pulled;
    controls[1].position = b - apart * pulled;
    if (sim.step(state, controls, 1e-3).status != StepStatus::Ok) return 400;
  }
  return steps;
}

}  // namespace

TEST(Extreme, JammedKnotHoldsThirtyNewtons) {
  // The jammed knot: one end stays pinned and the other becomes force-controlled, its pull ramped
  // from 2 N to 30 N over 100 ms and held (3-0 nylon breaks at 31 N). At 30 N the static strain
  // is F / (E A) = 30 / (3e9 pi 1e-8) = 32%: far outside a suture's elastic range (the model has
  // no plasticity or breakage), but inside the 50% at which the simulator declares a blow-up.
  // A real overhand knot holds to the breaking load, and so does this one: the contact force
  // (9 N at 0.85 D, 800 N at the 0.7 D hard gap) carries the load, every step is Ok, the links stay
  // at least the hard gap apart and the knot is still tied (links in contact).
  const auto line = knot_line();
  ThreadModel model = knot_model(static_cast<int>(polyline_length(line) / 1.25e-3) + 1);
  Simulator sim(model);
  ThreadState state = make_state_along(model, line);
  const int last = model.node_count - 1;
  const Vec3 a = state.position.front(), b = state.position.back();
  const Vec3 apart = (a - b).normalized();
  std::vector<ControlNode> controls = {pin(0, a), pin(last, b)};
  double pulled = 0;
  ASSERT_LT(tighten_knot(sim, state, controls, a, b, pulled), 400) << "the knot never jammed";
  controls[1].kind = ControlNode::Kind::Force;
  const int hold = long_tests() ? 200 : 20;
  const Outcome out = run_case(sim, state, controls, 1e-3, 100 + hold, [&](int k, std::vector<ControlNode>& c) {
    c[1].force = -apart * (2.0 + 28.0 * std::min(1.0, (k + 1) / 100.0));
  }, true);
  EXPECT_TRUE(out.finite);
  EXPECT_EQ(out.failed_steps, 0) << to_string(out.first_failure.status) << " at " << out.first_failure.stage;
  EXPECT_FALSE(out.passed_through);
  EXPECT_GE(out.min_gap, (model.min_gap_fraction - 0.005) * model.diameter);
  EXPECT_GE(sim.contacts().size(), 3u);
  // The pulled side carries the 30 N (strain 30 / (E A) = 0.32) and the knot holds it against the
  // pin: the pin feels a few newtons only, the knot gripping the thread like a capstan (the contact
  // projection's inelastic corrections resist sliding; self-friction is not modelled as such), and
  // it creeps at about 1 cm/s under the 30 N.
  EXPECT_GT(out.max_strain, 0.3);
  EXPECT_LT(out.max_strain, 0.5);
  EXPECT_LT(sim.control_forces()[0].norm(), 30.0);
}

TEST(Extreme, KnotPulledPastItsJamHolds) {
  // After the knot jams at 2 N both pinned ends are pulled on at 0.02 m/s for 0.6 s. It holds every
  // step (it used to let links pass through each other near 2.2 N, then to stop with a blow-up
  // near 5 N when the old 0.85 D hard gap capped the contact force at 2 N per contact).
  const auto line = knot_line();
  ThreadModel model = knot_model(static_cast<int>(polyline_length(line) / 1.25e-3) + 1);
  Simulator sim(model);
  ThreadState state = make_state_along(model, line);
  const Vec3 a = state.position.front(), b = state.position.back();
  const Vec3 apart = (a - b).normalized();
  std::vector<ControlNode> controls = {pin(0, a), pin(model.node_count - 1, b)};
  double pulled = 0;
  ASSERT_LT(tighten_knot(sim, state, controls, a, b, pulled), 400) << "the knot never jammed";
  double held_to = 0;
  for (int k = 0; k < 600; ++k) {
    pulled += 0.02e-3;
    controls[0].position = a + apart * pulled;
    controls[1].position = b - apart * pulled;
    const auto report = sim.step(state, controls, 1e-3);
    ASSERT_EQ(report.status, StepStatus::Ok) << "step " << k << ", end force " << sim.control_forces()[0].norm() << " N";
    ASSERT_GE(sim.contacts().size(), 3u) << "the knot came apart silently at step " << k << ", end force "
                                         << sim.control_forces()[0].norm() << " N";
    held_to = std::max(held_to, sim.control_forces()[0].norm());
  }
  // 12 mm of pull on a 6 cm thread of E A = 94 N: about 13 N at the ends (measured 13.5 N).
  EXPECT_GT(held_to, 10.0);
  EXPECT_TRUE(all_finite(state));
}

TEST(Extreme, ZeroDampingExplicitAtItsLimitKeepsEnergyBounded) {
  // No damping at all, the explicit scheme at 0.8 x its own stability limit on a softened thread
  // (stiffness x 1e-3): a symplectic method keeps a shadow energy, so the total energy oscillates
  // but does not grow. The bound, 2% of the energy exchanged (peak kinetic energy), is loose for
  // the symplectic scheme at h omega = 1.6 and would be broken by any exponential growth.
  ThreadMaterial soft = nylon(0.15, 60);
  soft.stiffness_scale = 1e-3;
  ThreadModel model = make_model(soft);
  model.terms.damping = false;
  model.terms.self_contact = false;
  Simulator sim(model, explicit_options(false));
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  const double dt = 0.8 * explicit_stability_limit(model).dt_max;
  const double e0 = compute_energy(model, state).total();
  double worst = 0, swing = 0;
  const int steps = long_tests() ? 100000 : 8000;
  ASSERT_TRUE(run(sim, state, controls, dt, steps, {}, [&](int) {
    const auto e = compute_energy(model, state);
    worst = std::max(worst, e.total() - e0);
    swing = std::max(swing, e.kinetic);
  }));
  EXPECT_TRUE(all_finite(state));
  EXPECT_GT(swing, 0);
  EXPECT_LT(worst, 0.02 * swing);
}

TEST(Extreme, ImplicitAtFiveMillisecondsStaysPhysical) {
  // dt = 5 ms (five haptic ticks) on real nylon released level with every term on: the implicit
  // scheme is stable (energy never rises above the start: backward Euler only dissipates), the
  // strain stays at its static scale (weight / EA ~ 1e-6, dynamic overshoot included < 0.5%),
  // and after 2 s the thread hangs below its pin.
  ThreadModel model = make_model(nylon(0.15, 120));
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  const double e0 = compute_energy(model, state).total();
  double highest = -1e9;
  const Outcome out = run_case(sim, state, controls, 5e-3, 400, [&](int, std::vector<ControlNode>&) {
    highest = std::max(highest, compute_energy(model, state).total());
  });
  EXPECT_TRUE(out.finite);
  EXPECT_EQ(out.failed_steps, 0);
  EXPECT_LE(highest, e0 + 1e-9 * std::abs(e0));
  EXPECT_LT(out.max_strain, 0.005);
  EXPECT_LT(state.position.back().z(), -0.12);
}

TEST(Extreme, ExplicitAtFiveMillisecondsStopsWithAClearStatus) {
  // The paper's scheme 6,000 times past its limit (0.8 us on real nylon) without automatic
  // sub-steps: it must not run on silently. Outcome: within three steps a step reports a blow-up
  // or a non-finite value (named stage), and the state is left as it was before that step.
  ThreadModel model = make_model(nylon(0.15, 120));
  ASSERT_LT(explicit_stability_limit(model).dt_max, 5e-6);
  Simulator sim(model, explicit_options(false));
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  // The first step from rest is a uniform fall (no elastic force yet); the zig-zag modes then grow
  // by a factor ~ (h omega)^2 ~ 4e7 per step, so within three steps the step must be refused.
  const Outcome out = run_case(sim, state, controls, 5e-3, 5);
  EXPECT_TRUE(out.finite);
  EXPECT_LE(out.ok_steps, 3);
  EXPECT_TRUE(out.first_failure.status == StepStatus::BlowUp || out.first_failure.status == StepStatus::NonFinite)
      << to_string(out.first_failure.status);
  EXPECT_FALSE(out.first_failure.stage.empty());
  EXPECT_TRUE(out.restored);
}

TEST(Extreme, ExplicitWithAutomaticSubstepsRunsPastItsLimit) {
  // The same thread, softened (stiffness x 1e-3, limit ~25 us), at 1 ms with explicit_auto_substeps:
  // the simulator takes sub-steps of at most 0.8 x the limit and stays finite and physical.
  ThreadMaterial soft = nylon(0.15, 120);
  soft.stiffness_scale = 1e-3;
  ThreadModel model = make_model(soft);
  model.terms.self_contact = false;
  Simulator sim(model, explicit_options(true));
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  const Outcome out = run_case(sim, state, controls, 1e-3, 50);
  EXPECT_TRUE(out.finite);
  EXPECT_EQ(out.failed_steps, 0);
  EXPECT_GE(sim.last_substeps(), static_cast<int>(1e-3 / (0.8 * explicit_stability_limit(model).dt_max)));
  EXPECT_LT(out.max_strain, 0.01);
}

TEST(Extreme, VeryShortLinksOfATenthOfAMillimetre) {
  // 120 links of 0.1 mm (half the diameter): stretch stiffness E A / l ~ 1e6 N/m on 4 ug nodes.
  // The thread hangs from one end and swings, self-contact on (contact_skip keeps neighbouring
  // links from repelling). Stays finite, strain tiny, every step Ok.
  ThreadMaterial material = nylon(119 * 0.1e-3, 120);
  ThreadModel model = make_model(material);
  ASSERT_NEAR(model.link_rest_length[0], 1e-4, 1e-9);
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, -1));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  const Outcome out = run_case(sim, state, controls, 1e-3, long_tests() ? 1000 : 150);
  EXPECT_TRUE(out.finite);
  EXPECT_EQ(out.failed_steps, 0) << to_string(out.first_failure.status) << " at " << out.first_failure.stage;
  EXPECT_LT(out.max_strain, 0.01);
  // It has swung down: the free end is below the pin by most of the thread's length.
  EXPECT_LT(state.position.back().z(), -0.5 * material.length);
}

TEST(Extreme, TenfoldNodeCountInAKnot) {
  // The overhand knot with 1,200 nodes instead of ~120 (links of 0.1 mm, half the diameter), both
  // ends pulled apart at 0.2 m/s. Every step Ok, no link passes through another, and the gap
  // between non-adjacent links stays above 0.8 diameters (the hard gap is 0.7; the contact force
  // keeps them further apart at this speed).
  const auto line = knot_line();
  ThreadModel model = knot_model(1200);
  Simulator sim(model);
  ThreadState state = make_state_along(model, line);
  const Vec3 a = state.position.front(), b = state.position.back();
  const Vec3 apart = (a - b).normalized();
  std::vector<ControlNode> controls = {pin(0, a), pin(1199, b)};
  const Outcome out = run_case(sim, state, controls, 1e-3, long_tests() ? 200 : 12, [&](int k, std::vector<ControlNode>& c) {
    c[0].position = a + apart * 0.2e-3 * (k + 1);
    c[1].position = b - apart * 0.2e-3 * (k + 1);
  }, true);
  EXPECT_TRUE(out.finite);
  EXPECT_EQ(out.failed_steps, 0) << to_string(out.first_failure.status) << " at " << out.first_failure.stage;
  EXPECT_FALSE(out.passed_through);
  EXPECT_GE(out.min_gap, 0.8 * model.diameter);
  EXPECT_LT(out.max_strain, 0.01);
}

TEST(Extreme, HairpinFoldedBackOnItselfAndPulled) {
  // A thread folded back on itself: two straight 7 cm halves one diameter apart (centre lines),
  // joined by a half-turn, the two ends pinned and pulled away from the fold at 0.1 m/s so that the
  // halves slide along each other. Every step Ok, no pass-through, and the halves stay apart by at
  // least 0.8 diameters.
  ThreadMaterial material = nylon(0.14, 113);
  ThreadModel model = make_model(material);
  const double d = model.diameter, half = 0.0705;
  std::vector<Vec3> line;
  for (int k = 0; k <= 100; ++k) line.push_back(Vec3(-half + half * k / 100.0, 0, 0));
  for (int k = 1; k < 20; ++k) {
    const double angle = std::numbers::pi * k / 20.0;
    line.push_back(Vec3(0.5 * d * std::sin(angle), 0.5 * d * (1 - std::cos(angle)), 0));
  }
  for (int k = 0; k <= 100; ++k) line.push_back(Vec3(-half * k / 100.0, d, 0));
  ThreadState state = make_state_along(model, line);
  Simulator sim(model);
  const int last = model.node_count - 1;
  const Vec3 a = state.position.front(), b = state.position.back();
  std::vector<ControlNode> controls = {pin(0, a), pin(last, b)};
  const Outcome out = run_case(sim, state, controls, 1e-3, long_tests() ? 300 : 60, [&](int k, std::vector<ControlNode>& c) {
    c[0].position = a - Vec3(0.1e-3 * (k + 1), 0, 0);
    c[1].position = b - Vec3(0.1e-3 * (k + 1), 0, 0);
  }, true);
  EXPECT_TRUE(out.finite);
  EXPECT_EQ(out.failed_steps, 0) << to_string(out.first_failure.status) << " at " << out.first_failure.stage;
  EXPECT_FALSE(out.passed_through);
  EXPECT_GE(out.min_gap, 0.8 * d);
}

TEST(Extreme, NodeTeleportedTwoCentimetresInOneStep) {
  // An instrument appears in the middle of a thread hung between two pins: the middle node becomes
  // a pinned control 2 cm from where it was, within one 1 ms step (16 link lengths). The links next
  // to it cannot follow in one step without a strain far past 50%, so the step must not be
  // accepted silently with such links: it either completes (sub-steps spread the move) with the
  // strain back under 1% a few steps later, or stops with a blow-up status and the state restored.
  ThreadModel model = make_model(nylon(0.15, 121));
  Simulator sim(model);
  ThreadState state = make_state_along(model, parabola_polyline(0.05, 0.15));
  const Vec3 a = state.position.front(), b = state.position.back();
  std::vector<ControlNode> controls = {pin(0, a), pin(120, b)};
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 20));
  const ThreadState before = state;
  const Vec3 target = state.position[60] + Vec3(0, 0.02, 0);
  controls.push_back(pin(60, target));
  const StepReport report = sim.step(state, controls, 1e-3);
  EXPECT_TRUE(all_finite(state));
  if (report.status == StepStatus::Ok) {
    EXPECT_LT((state.position[60] - target).norm(), 1e-12);
    const Outcome settle = run_case(sim, state, controls, 1e-3, 50);
    EXPECT_TRUE(settle.finite);
    EXPECT_EQ(settle.failed_steps, 0);
    EXPECT_LT(sim.max_strain(), 0.01);
  } else {
    EXPECT_EQ(report.status, StepStatus::BlowUp) << to_string(report.status);
    for (int i = 0; i < model.node_count; ++i) EXPECT_EQ(state.position[i], before.position[i]) << "node " << i;
  }
}
