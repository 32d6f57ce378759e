// The simulator against closed forms (domain.md section 3), conservation laws, stiff and extreme
// cases, determinism and allocation-freedom.
#include "lapknot/physics/simulator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <numbers>

#include "crossing_check.hpp"
#include "physics_scenes.hpp"

using namespace lapknot::physics;
using namespace lapknot::physics::testing;

// Counts every operator new in this test executable (alloc_counter.cpp).
long allocation_count();

namespace {

ThreadModel chain_model(double length, int nodes, bool bend) {
  ThreadModel m = make_model(nylon(length, nodes));
  m.terms.bend = bend;
  m.terms.twist = false;
  m.terms.self_contact = false;
  return m;
}

// Catenary parameter a for span 2b and length L: L = 2 a sinh(b / a), by bisection.
double catenary_parameter(double half_span, double length) {
  double lo = half_span / 50, hi = 1e3;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (2 * mid * std::sinh(half_span / mid) > length ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

TEST(Simulator, CatenarySagWithinOnePercent) {
  // An inextensible chain (no bending) hung between two pins 2b apart.
  const double length = 0.15, half_span = 0.05;
  ThreadModel model = chain_model(length, 120, false);
  model.environment_damping = 20;  // settle in well under the simulated time
  Simulator sim(model);
  ThreadState state = make_state_along(model, parabola_polyline(half_span, length));
  std::vector<ControlNode> controls = {pin(0, state.position.front()), pin(119, state.position.back())};
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 4000));
  double lowest = 0;
  for (const auto& x : state.position) lowest = std::min(lowest, x.z());
  const double a = catenary_parameter(half_span, length);
  const double sag = a * (std::cosh(half_span / a) - 1);
  EXPECT_NEAR(-lowest / sag, 1.0, 0.01) << "sag " << -lowest << " m, closed form " << sag << " m";
  // The pins carry the whole weight between them.
  const Vec3 carried = sim.control_forces()[0] + sim.control_forces()[1];
  EXPECT_NEAR(carried.z() / (model.total_mass() * -9.81), 1.0, 0.01);
  EXPECT_LT(sim.max_strain(), 1e-4);
}

TEST(Simulator, FirstSwingModeOfAHangingChainWithinTwoPercent) {
  // omega_1 = (j01 / 2) sqrt(g / L). Start in the first mode shape x(z) = eps J0(j01 sqrt(z / L)),
  // z measured up from the free end, and time zero crossings of the free end.
  const double length = 0.15;
  ThreadModel model = chain_model(length, 120, false);
  model.terms.damping = false;
  Simulator sim(model);
  const double j01 = 2.40483, eps = 2e-3;
  std::vector<Vec3> shape;
  for (int k = 0; k <= 600; ++k) {
    const double z = length * (1 - k / 600.0);  // from the top (z = L above the free end) down
    shape.push_back(Vec3(eps * std::cyl_bessel_j(0, j01 * std::sqrt(z / length)), 0, -(length - z)));
  }
  // The bent shape is a little longer than the straight thread; make_state_along keeps link lengths.
  ThreadState state = make_state_along(model, shape);
  std::vector<ControlNode> controls = {pin(0, state.position[0])};
  const double dt = 1e-3;
  std::vector<double> crossings;
  double previous = state.position.back().x();
  ASSERT_TRUE(run(sim, state, controls, dt, 2500, {}, [&](int k) {
    const double x = state.position.back().x();
    if ((previous < 0) != (x < 0)) crossings.push_back((k + previous / (previous - x)) * dt);
    previous = x;
  }));
  ASSERT_GE(crossings.size(), 6u);
  const double period = 2 * (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
  const double expected = 2 * std::numbers::pi / (0.5 * j01 * std::sqrt(9.81 / length));
  EXPECT_NEAR(period / expected, 1.0, 0.02) << "period " << period << " s, closed form " << expected << " s";
}

TEST(Simulator, CantileverSelfWeightDeflection) {
  // Clamped (nodes 0 and 1 pinned) horizontal nylon; tip deflection q L^4 / (8 B), small (~2%).
  const double length = 0.05;
  ThreadModel model = chain_model(length, 101, true);
  model.environment_damping = 30;
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, state.position[0]), pin(1, state.position[1])};
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 3000));
  const double link = model.link_rest_length[0];
  const double free_length = length - link;  // the clamp is at node 1
  const double q = model.total_mass() / length * 9.81;
  const double bending = model.bend_stiffness[5] * link;
  const double expected = q * std::pow(free_length, 4) / (8 * bending);
  EXPECT_NEAR(-state.position.back().z() / expected, 1.0, 0.03)
      << "tip " << -state.position.back().z() << " m, closed form " << expected << " m";
}

TEST(Simulator, BraidedSilkSagsAsItsReducedBendingStiffnessPredicts) {
  // The silk-2-0 preset keeps 1% of a solid rod's E I (a braid). Clamped horizontal, 15 mm: the
  // closed-form tip deflection q L^4 / (8 B) with B = 0.01 E pi d^4 / 64 from the material values
  // (not from the model), small (~1% of L) so that linear theory holds. A solid rod of the same
  // silk sags 100 times less: the fraction acts in the dynamics, not only in the constants.
  const double length = 0.015;
  const int nodes = 121;
  const auto sag = [&](double fraction) {
    ThreadMaterial silk = suture_preset("silk-2-0");
    silk.length = length;
    silk.node_count = nodes;
    silk.bending_fraction = fraction;
    ThreadModel model = make_model(silk);
    model.terms.twist = false;
    model.terms.self_contact = false;
    model.environment_damping = 40;
    Simulator sim(model);
    ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
    std::vector<ControlNode> controls = {pin(0, state.position[0]), pin(1, state.position[1])};
    EXPECT_TRUE(run(sim, state, controls, 1e-3, 3000));
    return -state.position.back().z();
  };
  const ThreadMaterial silk = suture_preset("silk-2-0");
  const double area = std::numbers::pi * silk.diameter * silk.diameter / 4;
  const double bending = silk.bending_fraction * silk.youngs_modulus * std::numbers::pi * std::pow(silk.diameter, 4) / 64;
  const double q = silk.density * area * 9.81;
  const double free_length = length - length / (nodes - 1);  // the clamp is at node 1
  const double expected = q * std::pow(free_length, 4) / (8 * bending);
  const double braided = sag(silk.bending_fraction);
  EXPECT_NEAR(braided / expected, 1.0, 0.03) << "tip " << braided << " m, closed form " << expected << " m";
  EXPECT_NEAR(braided / sag(1.0), 1 / silk.bending_fraction, 0.03 / silk.bending_fraction);
}

TEST(Simulator, EndMomentRollsTheThreadIntoACircle) {
  // M = 2 pi B / L at the free end, as a follower couple on the last two nodes; no gravity.
  const double length = 0.05;
  ThreadModel model = chain_model(length, 80, true);
  model.terms.gravity = false;
  model.environment_damping = 40;
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  const double link = model.link_rest_length[0];
  const double free_length = length - link;
  const double moment = 2 * std::numbers::pi * model.bend_stiffness[5] * link / free_length;
  std::vector<ControlNode> controls = {pin(0, state.position[0]), pin(1, state.position[1]), {}, {}};
  controls[2].kind = controls[3].kind = ControlNode::Kind::Force;
  controls[2].node = 79;
  controls[3].node = 78;
  // The couple is ramped up over 2 s and then held for 2 s: the end state is static, and each
  // step rotates the links only a little (a follower couple applied at once would ask one
  // linearised step to roll the thread up).
  const auto follow = [&](int k, std::vector<ControlNode>& c) {
    const Vec3 tangent = (state.position[79] - state.position[78]).normalized();
    const Vec3 normal = Vec3(0, 0, 1).cross(tangent);  // bend in the x-y plane
    const double ramp = std::min(1.0, k / 2000.0);
    c[2].force = ramp * moment / link * normal;
    c[3].force = -ramp * moment / link * normal;
  };
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 4000, follow));
  // Nodes 1..78 are the vertices of the rolled-up polygon (78 equal turns make a full turn), so
  // their mean is its centre; each lies at radius L / (2 pi), up to the polygon's l / (2 sin(th/2))
  // vs L / (2 pi) (0.03%) and the (1 - cos) vs th^2 / 2 bending law (0.1%): 1% is ample.
  const double radius = free_length / (2 * std::numbers::pi);
  Vec3 centre = Vec3::Zero();
  for (int i = 1; i <= 78; ++i) centre += state.position[i] / 78.0;
  for (int i = 1; i < 80; ++i) {
    EXPECT_NEAR((state.position[i] - centre).norm() / radius, 1.0, 0.01) << "node " << i;
  }
  // The free end has come round to the clamp.
  EXPECT_LT((state.position[79] - state.position[1]).norm(), 0.03 * free_length);
}

TEST(Simulator, DampedEnergyNeverIncreases) {
  for (Integrator integrator : {Integrator::ImplicitEuler, Integrator::SemiImplicitEuler}) {
    ThreadMaterial soft = nylon(0.15, 40);
    soft.stiffness_scale = 1e-3;  // so that the explicit scheme is stable at this dt
    ThreadModel model = make_model(soft);
    model.terms.self_contact = false;
    model.terms.twist = false;
    SimulatorOptions options;
    options.integrator = integrator;
    Simulator sim(model, options);
    ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 1));
    std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
    const double dt = integrator == Integrator::ImplicitEuler ? 1e-3 : 0.5 * explicit_stability_limit(model).dt_max;
    double previous = compute_energy(model, state).total();
    // Relative tolerance: rounding of a sum of ~1e-4 J terms.
    ASSERT_TRUE(run(sim, state, controls, dt, 2000, {}, [&](int k) {
      const double e = compute_energy(model, state).total();
      EXPECT_LE(e, previous + 1e-12 * std::abs(previous)) << to_string(integrator) << " step " << k;
      previous = e;
    }));
  }
}

TEST(Simulator, UndampedExplicitEnergyDriftIsBounded) {
  // Symplectic Euler conserves a shadow energy: the drift stays bounded (here within 1% of the
  // energy exchanged) over many periods rather than growing.
  ThreadMaterial soft = nylon(0.1, 30);
  soft.stiffness_scale = 1e-4;
  ThreadModel model = make_model(soft);
  model.terms.damping = model.terms.self_contact = model.terms.twist = false;
  SimulatorOptions options;
  options.integrator = Integrator::SemiImplicitEuler;
  Simulator sim(model, options);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  const double e0 = compute_energy(model, state).total();
  const double dt = 0.2 * explicit_stability_limit(model).dt_max;
  double worst = 0, swing = 0;
  ASSERT_TRUE(run(sim, state, controls, dt, 20000, {}, [&](int) {
    const auto e = compute_energy(model, state);
    worst = std::max(worst, std::abs(e.total() - e0));
    swing = std::max(swing, e.kinetic);
  }));
  EXPECT_GT(swing, 0);
  EXPECT_LT(worst, 0.01 * swing);
}

TEST(Simulator, RealNylonAtOneMillisecondForTenSeconds) {
  // The stiff case: 3-0 nylon at full stiffness, 120 nodes over 15 cm, every term but contact,
  // hung between pins: no NaN, strain below 0.5%, sag still the catenary's within 2% (bending
  // stiffens real nylon a little against the pure chain).
  ThreadModel model = make_model(nylon(0.15, 120));
  model.terms.self_contact = false;
  Simulator sim(model);
  const double half_span = 0.06;
  ThreadState state = make_state_along(model, parabola_polyline(half_span, 0.15));
  std::vector<ControlNode> controls = {pin(0, state.position.front()), pin(119, state.position.back())};
  double worst_strain = 0;
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 10000, {}, [&](int) { worst_strain = std::max(worst_strain, sim.max_strain()); }));
  EXPECT_LT(worst_strain, 0.005);
  double lowest = 0;
  for (const auto& x : state.position) {
    ASSERT_TRUE(std::isfinite(x.norm()));
    lowest = std::min(lowest, x.z());
  }
  const double a = catenary_parameter(half_span, 0.15);
  EXPECT_NEAR(-lowest / (a * (std::cosh(half_span / a) - 1)), 1.0, 0.05);
}

TEST(Simulator, StableAtTwoMilliseconds) {
  ThreadModel model = make_model(nylon(0.15, 120));
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  ASSERT_TRUE(run(sim, state, controls, 2e-3, 2000));
  // After 4 s it hangs: the free end is (close to) one thread length below the pin.
  EXPECT_NEAR(state.position.back().z(), -0.15, 0.01);
  EXPECT_LT(sim.max_strain(), 0.005);
}

TEST(Simulator, EndYankedAtTenMetresPerSecondStaysFinite) {
  ThreadModel model = make_model(nylon(0.15, 120));
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  int bad_steps = 0;
  for (int k = 0; k < 200; ++k) {
    // 10 m/s sideways for 20 ms, then hold.
    controls[0].position = Vec3(0, 10.0 * 1e-3 * std::min(k + 1, 20), 0);
    const auto report = sim.step(state, controls, 1e-3);
    if (report.status != StepStatus::Ok) ++bad_steps;
    for (const auto& x : state.position) ASSERT_TRUE(std::isfinite(x.norm()));
  }
  EXPECT_EQ(bad_steps, 0);
  EXPECT_LT(sim.max_strain(), 0.01);
}

TEST(Simulator, ZeroDampingImplicitStaysBounded) {
  ThreadModel model = make_model(nylon(0.15, 120));
  model.terms.damping = false;
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  const double e0 = compute_energy(model, state).total();
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 3000));
  // Backward Euler only removes energy: never above the start.
  EXPECT_LE(compute_energy(model, state).total(), e0 + 1e-12);
}

TEST(Simulator, NonFiniteControlIsReportedAndTheStateRestored) {
  ThreadModel model = make_model(nylon(0.15, 40));
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 10));
  const ThreadState before = state;
  controls[0].position = Vec3(std::nan(""), 0, 0);
  const auto report = sim.step(state, controls, 1e-3);
  EXPECT_NE(report.status, StepStatus::Ok);
  EXPECT_FALSE(report.stage.empty());
  EXPECT_EQ(state.position, before.position);
  EXPECT_EQ(state.time, before.time);
  for (const auto& f : sim.control_forces()) EXPECT_EQ(f.norm(), 0);
  // And it goes on when the input is good again.
  controls[0].position = Vec3::Zero();
  EXPECT_EQ(sim.step(state, controls, 1e-3).status, StepStatus::Ok);
}

TEST(Simulator, CoincidentInitialNodesAreRefused) {
  ThreadModel model = make_model(nylon(0.15, 40));
  const std::vector<Vec3> folded = {Vec3(0, 0, 0), Vec3(0.1, 0, 0), Vec3(0, 0, 0), Vec3(0.1, 0, 0)};
  // Folding back exactly onto itself makes nodes coincide: a clear error, not a NaN later.
  ThreadModel long_model = make_model(nylon(0.3, 4));
  EXPECT_THROW(make_state_along(long_model, folded), std::invalid_argument);
  EXPECT_THROW(make_state_along(model, std::vector<Vec3>{Vec3::Zero(), Vec3::Zero()}), std::invalid_argument);
}

TEST(Simulator, SameSceneSameBits) {
  auto run_once = [] {
    ThreadModel model = make_model(nylon(0.12, 100));
    Simulator sim(model);
    ThreadState state = make_state_along(model, overhand_polyline(0.008, 0.05));
    std::vector<ControlNode> controls = {pin(0, state.position.front()), pin(99, state.position.back())};
    const Vec3 a = state.position.front(), b = state.position.back();
    run(sim, state, controls, 1e-3, 300, [&](int k, std::vector<ControlNode>& c) {
      c[0].position = a + (a - b).normalized() * 1e-4 * k;
      c[1].position = b - (a - b).normalized() * 1e-4 * k;
    });
    return state;
  };
  const ThreadState first = run_once(), second = run_once();
  ASSERT_EQ(first.position.size(), second.position.size());
  EXPECT_EQ(std::memcmp(first.position.data(), second.position.data(), first.position.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(first.velocity.data(), second.velocity.data(), first.velocity.size() * sizeof(Vec3)), 0);
}

TEST(Simulator, NoHeapAllocationInsideStepAfterWarmUp) {
  for (Integrator integrator : {Integrator::ImplicitEuler, Integrator::SemiImplicitEuler}) {
    ThreadModel model = make_model(nylon(0.12, 100));
    SimulatorOptions options;
    options.integrator = integrator;
    options.newton_iterations = 2;
    Simulator sim(model, options);
    ThreadState state = make_state_along(model, overhand_polyline(0.008, 0.05));
    std::vector<ControlNode> controls = {pin(0, state.position.front()), pin(99, state.position.back())};
    const double dt = integrator == Integrator::ImplicitEuler ? 1e-3 : 0.5 * explicit_stability_limit(model).dt_max;
    ASSERT_TRUE(run(sim, state, controls, dt, 20));  // warm-up: pair lists reach their size
    const long before = allocation_count();
    ASSERT_TRUE(run(sim, state, controls, dt, 50));
    EXPECT_EQ(allocation_count() - before, 0) << to_string(integrator);
  }
}

TEST(Simulator, OverhandKnotPulledTightAtHalfAMetrePerSecondKeepsItsTopology) {
  // Real 3-0 nylon with an overhand knot; both ends pulled apart at 0.5 m/s until the knot jams
  // (the end force passes 2 N), then held. Every step: no link passes through another (checked
  // against the straight-line motion of each step) and the gap between non-adjacent links stays
  // at least the hard minimum gap.
  const auto polyline = overhand_polyline(0.005, 0.03);
  const double length = polyline_length(polyline);
  ThreadModel model = make_model(nylon(length, static_cast<int>(length / 1.25e-3) + 1));
  Simulator sim(model);
  ThreadState state = make_state_along(model, polyline);
  const int last = model.node_count - 1;
  std::vector<ControlNode> controls = {pin(0, state.position.front()), pin(last, state.position.back())};
  const Vec3 a = state.position.front(), b = state.position.back();
  const Vec3 apart = (a - b).normalized();
  double pulled = 0, worst_gap = 1, peak_force = 0;
  int held = 0;
  for (int k = 0; k < 2000 && held < 100; ++k) {
    if (peak_force < 2.0) pulled += 0.5 * 1e-3;
    else ++held;
    controls[0].position = a + apart * pulled;
    controls[1].position = b - apart * pulled;
    const std::vector<Vec3> before = state.position;
    const auto report = sim.step(state, controls, 1e-3);
    ASSERT_EQ(report.status, StepStatus::Ok) << "step " << k << " at " << report.stage;
    const auto crossing = find_pass_through(before, state.position);
    ASSERT_FALSE(crossing.found()) << "links " << crossing.link_a << " and " << crossing.link_b << " at step " << k;
    worst_gap = std::min(worst_gap, sim.min_link_distance());
    peak_force = std::max(peak_force, sim.control_forces()[0].norm());
  }
  EXPECT_EQ(held, 100) << "the knot never jammed";
  // The hard gap is min_gap_fraction (0.7) diameters: while the knot is yanked shut at 0.5 m/s the
  // projection is what stops the links (the contact force would need the overlap to grow).
  EXPECT_GE(worst_gap, (model.min_gap_fraction - 0.005) * model.diameter);
  // Still knotted: the tight knot has links in contact.
  EXPECT_GT(sim.contacts().size(), 4u);
}

TEST(Simulator, SubstepObserverSeesEveryAcceptedSubstepAndChangesNothing) {
  // An overhand knot whose ends are pulled apart at 1 m/s: 1 mm per 1 ms step, about three
  // diameters, so the adaptive sub-stepping must split the steps (max_substep_motion is half a
  // diameter) and undo the trial sub-steps that moved too far. The observer must see exactly the
  // accepted ones, in time order, end on the state step() returns, and leave the physics bit for
  // bit as a twin simulator without an observer computes it.
  const auto polyline = overhand_polyline(0.005, 0.03);
  const double length = polyline_length(polyline);
  const ThreadModel model = make_model(nylon(length, static_cast<int>(length / 1.25e-3) + 1));
  Simulator watched(model), plain(model);
  const ThreadState initial = make_state_along(model, polyline);
  ThreadState state = initial, twin = initial;
  const int last = model.node_count - 1;
  const Vec3 a = initial.position.front(), b = initial.position.back();
  const Vec3 apart = (a - b).normalized();
  std::vector<ControlNode> controls = {pin(0, a), pin(last, b)};
  std::vector<ThreadState> seen;
  watched.set_substep_observer([&](const ThreadState& s) { seen.push_back(s); });
  int steps_split_after_a_rejection = 0;
  for (int k = 1; k <= 30; ++k) {
    controls[0].position = a + apart * (1e-3 * k);
    controls[1].position = b - apart * (1e-3 * k);
    seen.clear();
    const double start_time = state.time;
    const long substeps_before = watched.profile().substeps, rejected_before = watched.profile().rejected;
    ASSERT_EQ(watched.step(state, controls, 1e-3).status, StepStatus::Ok) << "step " << k;
    ASSERT_EQ(plain.step(twin, controls, 1e-3).status, StepStatus::Ok) << "step " << k;
    // No sub-step fails in this scene, so the profile's count is the accepted sub-steps too.
    ASSERT_EQ(static_cast<int>(seen.size()), watched.last_substeps()) << "step " << k;
    EXPECT_EQ(static_cast<long>(seen.size()), watched.profile().substeps - substeps_before) << "step " << k;
    if (watched.last_substeps() > 1 && watched.profile().rejected > rejected_before) ++steps_split_after_a_rejection;
    double previous_time = start_time;
    for (const ThreadState& s : seen) {
      EXPECT_GT(s.time, previous_time) << "step " << k;
      previous_time = s.time;
    }
    const ThreadState& end = seen.back();
    EXPECT_EQ(end.time, state.time);
    const std::size_t bytes = state.position.size() * sizeof(Vec3);
    EXPECT_EQ(std::memcmp(end.position.data(), state.position.data(), bytes), 0) << "step " << k;
    EXPECT_EQ(std::memcmp(end.velocity.data(), state.velocity.data(), bytes), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(twin.position.data(), state.position.data(), bytes), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(twin.velocity.data(), state.velocity.data(), bytes), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(twin.torsion.data(), state.torsion.data(), state.torsion.size() * sizeof(double)), 0);
    ASSERT_EQ(std::memcmp(twin.torsion_rate.data(), state.torsion_rate.data(), state.torsion_rate.size() * sizeof(double)), 0);
  }
  // The scene did what it is here for: steps split after undoing a sub-step that moved too far.
  EXPECT_GT(steps_split_after_a_rejection, 0);
  EXPECT_EQ(watched.profile().rejected, plain.profile().rejected);
}

TEST(Simulator, SubstepObserverSeesTheOneSubstepOfAnUnsplitStep) {
  // Without self-contact a step is one sub-step: one call per step, with the step's end state.
  ThreadModel model = chain_model(0.15, 40, true);
  Simulator sim(model);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero())};
  int calls = 0;
  std::vector<Vec3> last_seen;
  sim.set_substep_observer([&](const ThreadState& s) {
    ++calls;
    last_seen = s.position;
  });
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 10));
  EXPECT_EQ(calls, 10);
  EXPECT_EQ(std::memcmp(last_seen.data(), state.position.data(), state.position.size() * sizeof(Vec3)), 0);
  // A failed step (a non-finite control) is not reported; removing the observer stops the calls.
  controls[0].position = Vec3(std::nan(""), 0, 0);
  EXPECT_NE(sim.step(state, controls, 1e-3).status, StepStatus::Ok);
  EXPECT_EQ(calls, 10);
  controls[0].position = Vec3::Zero();
  sim.set_substep_observer({});
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 3));
  EXPECT_EQ(calls, 10);
}

TEST(Simulator, AStepThatFailsPartwayLeavesTheStateAsItWasAtTheStart) {
  // With self-contact a step is taken in adaptive sub-steps, the controls interpolated across it.
  // Here the second node is dragged 3 links along the chain in one step, so the first link's
  // strain grows with the step's fraction f (3 f): the early sub-steps pass the blow-up check
  // (strain 0.5), a later one fails even at the smallest sub-step. The whole step must then be
  // undone, the sub-steps already taken too: same bits and same time as before the call. (With
  // tear_on_blowup the overstretched link would part instead and the step succeed: off here.)
  ThreadModel model = chain_model(0.15, 40, true);
  model.terms.self_contact = true;
  SimulatorOptions options;
  options.tear_on_blowup = false;
  Simulator sim(model, options);
  ThreadState state = make_straight_state(model, Vec3::Zero(), Vec3(1, 0, 0));
  const double link = model.link_rest_length[0];
  std::vector<ControlNode> controls = {pin(0, Vec3::Zero()), pin(1, Vec3(link, 0, 0))};
  ASSERT_TRUE(run(sim, state, controls, 1e-3, 3));
  int observed = 0;
  sim.set_substep_observer([&](const ThreadState&) { ++observed; });
  const ThreadState before = state;
  controls[1].position = Vec3(4 * link, 0, 0);
  const StepReport report = sim.step(state, controls, 1e-3);
  EXPECT_EQ(report.status, StepStatus::BlowUp);
  EXPECT_GT(observed, 0);  // it did get partway: some sub-steps were accepted first
  EXPECT_EQ(state.time, before.time);
  auto same = [](const auto& a, const auto& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
  };
  EXPECT_TRUE(same(state.position, before.position));
  EXPECT_TRUE(same(state.velocity, before.velocity));
  EXPECT_TRUE(same(state.torsion, before.torsion));
  EXPECT_TRUE(same(state.torsion_rate, before.torsion_rate));
}
