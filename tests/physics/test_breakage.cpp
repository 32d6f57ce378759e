// Real breakage (issue 19.5): a link pulled past the thread's breaking load parts, and the thread
// goes on as two pieces, each simulated on, with nothing acting across the cut.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <tuple>

#include "lapknot/physics/environment.hpp"
#include "physics_scenes.hpp"

using namespace lapknot::physics;
using lapknot::physics::testing::pin;

namespace {

// 5 cm of 3-0 nylon in 40 links, lying along +x from the origin.
ThreadModel five_centimetres(bool gravity) {
  ThreadModel model = make_model(lapknot::physics::testing::nylon(0.05, 41));
  model.terms.gravity = gravity;
  return model;
}

// E A of the model's links: the stretch stiffness times the rest length (the same for every link).
double axial_stiffness(const ThreadModel& m) { return m.stretch_stiffness[0] * m.link_rest_length[0]; }

struct Pull {
  int breaks_at_step = -1;
  double extension = 0;  // m, of the whole thread when a link parted
  LinkBreak parted;
};

// Node 0 pinned at the origin, the last node drawn along +x at `speed` for up to `steps` steps of
// 1 ms; stops at the first step in which a link parts.
Pull pull_until_it_parts(Simulator& sim, ThreadState& s, double speed, int steps) {
  const int last = sim.model().node_count - 1;
  const Vec3 end = s.position[last];
  std::vector<ControlNode> controls = {pin(0, s.position[0]), pin(last, end)};
  Pull out;
  for (int k = 0; k < steps; ++k) {
    const double extension = speed * 1e-3 * (k + 1);
    controls[1].position = end + Vec3(extension, 0, 0);
    EXPECT_EQ(sim.step(s, controls, 1e-3).status, StepStatus::Ok) << "step " << k;
    if (sim.last_break().link >= 0) {
      out.breaks_at_step = k;
      out.extension = extension;
      out.parted = sim.last_break();
      break;
    }
  }
  return out;
}

}  // namespace

TEST(Breakage, AStraightPullPartsTheThreadWhereItsTensionReachesTheBreakingLoad) {
  // Quasi-static (2 cm/s against a wave speed of 1.6 km/s): every link carries T = E A e / L, so
  // the thread parts when its extension reaches e_b = T_b L / (E A): 31 N x 50 mm / 94.2 N =
  // 16.4 mm for 3-0 nylon. The overload must last SimulatorOptions::breakage_steps (3) steps, so
  // the parting tension is past T_b by at most three steps' growth (E A v dt / L = 0.04 N each);
  // the extension agrees within 1% (the end nodes' half masses and the thread's damping lag a
  // little behind the pull, and the three steps add 0.06 mm).
  const ThreadModel model = five_centimetres(false);
  Simulator sim(model);
  ThreadState s = make_straight_state(model, Vec3::Zero(), Vec3::UnitX());
  const double length = model.total_length(), ea = axial_stiffness(model);
  const double expected = model.breaking_load * length / ea;
  const Pull pull = pull_until_it_parts(sim, s, 0.02, 1500);
  ASSERT_GE(pull.breaks_at_step, 0) << "never parted";
  EXPECT_NEAR(pull.extension, expected, 0.01 * expected);
  EXPECT_GT(pull.parted.tension, model.breaking_load);
  EXPECT_LT(pull.parted.tension, model.breaking_load + 0.15);
  EXPECT_NEAR(pull.parted.time, s.time, 1e-12);
  ASSERT_EQ(s.parted, std::vector<int>{pull.parted.link});
  const auto pieces = s.pieces();
  ASSERT_EQ(pieces.size(), 2u);
  EXPECT_EQ(pieces[0].first, 0);
  EXPECT_EQ(pieces[0].second, pull.parted.link);
  EXPECT_EQ(pieces[1].first, pull.parted.link + 1);
  EXPECT_EQ(pieces[1].second, model.node_count - 1);
}

TEST(Breakage, ThePiecesSpringBackAndHangFromTheirPinsWithNothingAcrossTheCut) {
  // With gravity: after the tear each piece hangs from its own pin. Every step is Ok, nothing else
  // parts, and once the recoil has died away each piece is at its rest length (no link strained
  // by more than its own weight could: 1e-3 is 10^4 times that), the cut's two ends apart.
  const ThreadModel model = five_centimetres(true);
  Simulator sim(model);
  ThreadState s = make_straight_state(model, Vec3::Zero(), Vec3::UnitX());
  const Pull pull = pull_until_it_parts(sim, s, 0.02, 1500);
  ASSERT_GE(pull.breaks_at_step, 0);
  const int last = model.node_count - 1, cut = pull.parted.link;
  std::vector<ControlNode> controls = {pin(0, s.position[0]), pin(last, s.position[last])};
  double fastest = 0;
  for (int k = 0; k < 2000; ++k) {
    ASSERT_EQ(sim.step(s, controls, 1e-3).status, StepStatus::Ok) << "step " << k << " after the tear";
    EXPECT_LT(sim.last_break().link, 0);
    for (const Vec3& v : s.velocity) fastest = std::max(fastest, v.norm());
  }
  EXPECT_EQ(s.parted.size(), 1u);
  EXPECT_LT(fastest, 100.0);  // a recoil, not a blow-up (blowup_speed: 1000 m/s)
  EXPECT_LT(sim.max_strain(), 1e-3);
  EXPECT_GT((s.position[cut + 1] - s.position[cut]).norm(), 5 * model.link_rest_length[cut]);
  // Each hangs below its pin (the link next to the drawn end carries the pull's wave first, so the
  // piece at that pin may be the pinned node alone).
  EXPECT_LT(s.position[cut].z(), -0.5 * cut * model.link_rest_length[0]);
  if (last - cut - 1 > 0) {
    EXPECT_LT(s.position[cut + 1].z(), -0.5 * (last - cut - 1) * model.link_rest_length[0]);
  }
  std::printf("parted link %d of %d at %.3f N; fastest node after the tear %.2f m/s\n", cut, last, pull.parted.tension, fastest);
}

TEST(Breakage, AThreadWithAPartedLinkMovesExactlyAsItsTwoPiecesWould) {
  // A 41-node thread parted at link 20 against two threads made of its two halves (the same nodes'
  // masses, links and bending), stepped side by side with gravity and a pin at each outer end:
  // nothing may act across the cut, so the nodes agree to rounding.
  ThreadModel whole = five_centimetres(true);
  const int cut = 20, n = whole.node_count;
  auto slice = [&](int first, int last) {
    ThreadModel m = whole;
    m.node_count = last - first + 1;
    auto nodes = [&](std::vector<double>& v) { v.assign(v.begin() + first, v.begin() + last + 1); };
    auto links = [&](std::vector<double>& v) { v.assign(v.begin() + first, v.begin() + last); };
    nodes(m.node_mass);
    nodes(m.node_inertia);
    nodes(m.bend_stiffness);
    links(m.link_rest_length);
    links(m.stretch_stiffness);
    links(m.torsion_stiffness);
    links(m.twist_coupling_stiffness);
    return m;
  };
  const ThreadModel left = slice(0, cut), right = slice(cut + 1, n - 1);
  ThreadState s = make_straight_state(whole, Vec3::Zero(), Vec3::UnitX());
  for (int i = cut + 1; i < n; ++i) s.position[i] += Vec3(0, 0.01, 0);  // 1 cm aside: no contact
  for (int i = 0; i < n; ++i) s.torsion[i] = 0.01 * i;                   // some twist to carry
  s.parted = {cut};
  ThreadState a, b;
  for (auto [piece, first, last] : {std::tuple{&a, 0, cut}, std::tuple{&b, cut + 1, n - 1}}) {
    piece->position.assign(s.position.begin() + first, s.position.begin() + last + 1);
    piece->velocity.assign(s.velocity.begin() + first, s.velocity.begin() + last + 1);
    piece->torsion.assign(s.torsion.begin() + first, s.torsion.begin() + last + 1);
    piece->torsion_rate.assign(s.torsion_rate.begin() + first, s.torsion_rate.begin() + last + 1);
  }
  Simulator sim(whole), sim_a(left), sim_b(right);
  const std::vector<ControlNode> controls = {pin(0, s.position[0]), pin(n - 1, s.position[n - 1])};
  const std::vector<ControlNode> controls_a = {pin(0, a.position[0])};
  const std::vector<ControlNode> controls_b = {pin(right.node_count - 1, b.position.back())};
  for (int k = 0; k < 300; ++k) {
    ASSERT_EQ(sim.step(s, controls, 1e-3).status, StepStatus::Ok);
    ASSERT_EQ(sim_a.step(a, controls_a, 1e-3).status, StepStatus::Ok);
    ASSERT_EQ(sim_b.step(b, controls_b, 1e-3).status, StepStatus::Ok);
  }
  double apart = 0, twist_apart = 0;
  for (int i = 0; i < n; ++i) {
    const ThreadState& piece = i <= cut ? a : b;
    const int j = i <= cut ? i : i - cut - 1;
    apart = std::max(apart, (s.position[i] - piece.position[j]).norm());
    twist_apart = std::max(twist_apart, std::abs(s.torsion[i] - piece.torsion[j]));
  }
  // The free ends fell about 4 cm (0.3 s of gravity on a pendulum); rounding differs at 1e-15.
  EXPECT_GT((s.position[cut] - a.position[0]).norm(), 0.01);
  EXPECT_LT(apart, 1e-9);
  EXPECT_LT(twist_apart, 1e-9);
  // Energy: the parted link stores none.
  EXPECT_NEAR(compute_energy(whole, s).stretch, compute_energy(left, a).stretch + compute_energy(right, b).stretch,
              1e-12);
}

TEST(Breakage, AnOverloadShorterThanTheBreakageStepsDoesNotPart) {
  // Drawn until the first step ends past the breaking load, then let back 1 mm: the overload lasted
  // one step, fewer than breakage_steps (3), and the thread stays whole. With breakage_steps = 1
  // the same motion parts it at that step.
  for (const int steps : {3, 1}) {
    const ThreadModel model = five_centimetres(false);
    SimulatorOptions options;
    options.breakage_steps = steps;
    Simulator sim(model, options);
    ThreadState s = make_straight_state(model, Vec3::Zero(), Vec3::UnitX());
    const int last = model.node_count - 1;
    const Vec3 end = s.position[last];
    std::vector<ControlNode> controls = {pin(0, s.position[0]), pin(last, end)};
    double extension = 0;
    for (int k = 0; k < 1500 && link_tension(model, s, last - 1) <= model.breaking_load; ++k) {
      extension += 0.02e-3;
      controls[1].position = end + Vec3(extension, 0, 0);
      ASSERT_EQ(sim.step(s, controls, 1e-3).status, StepStatus::Ok);
    }
    ASSERT_GT(link_tension(model, s, last - 1), model.breaking_load);
    controls[1].position = end + Vec3(extension - 1e-3, 0, 0);
    for (int k = 0; k < 20; ++k) ASSERT_EQ(sim.step(s, controls, 1e-3).status, StepStatus::Ok);
    if (steps == 3) {
      EXPECT_TRUE(s.parted.empty()) << "parted after an overload of one step";
      EXPECT_EQ(s.overload_steps, 0);
    } else {
      EXPECT_EQ(s.parted.size(), 1u);
    }
  }
}

TEST(Breakage, AJerkTooFastForTheSolverTearsTheSutureInsteadOfFaulting) {
  // The far pin jumps 25 mm along the thread in one 1 ms step: the 5 cm thread would have to
  // stretch by 50% at once, past the blow-up strain, in every retry. With breakage the step tears
  // a link instead (the tension it would have carried is far past the breaking load) and is taken
  // again, torn: Ok, and the thread goes on in two pieces. Without tear_on_blowup, or without
  // breakage, the same step is a fault and changes nothing.
  for (const int mode : {0, 1, 2}) {
    const ThreadModel model = five_centimetres(false);
    SimulatorOptions options;
    options.tear_on_blowup = mode != 1;
    options.breakage = mode != 2;
    Simulator sim(model, options);
    ThreadState s = make_straight_state(model, Vec3::Zero(), Vec3::UnitX());
    const ThreadState before = s;
    const int last = model.node_count - 1;
    const std::vector<ControlNode> controls = {pin(0, s.position[0]), pin(last, s.position[last] + Vec3(0.025, 0, 0))};
    const StepReport report = sim.step(s, controls, 1e-3);
    if (mode == 0) {
      ASSERT_EQ(report.status, StepStatus::Ok);
      ASSERT_EQ(s.parted.size(), 1u);
      EXPECT_EQ(sim.last_break().link, s.parted[0]);
      EXPECT_GT(sim.last_break().tension, 1.5 * model.breaking_load);  // a 50% strain: 47 N
      for (int k = 0; k < 500; ++k) ASSERT_EQ(sim.step(s, controls, 1e-3).status, StepStatus::Ok) << "step " << k;
      EXPECT_EQ(s.parted.size(), 1u);
      EXPECT_LT(sim.max_strain(), 1e-3);
    } else {
      EXPECT_EQ(report.status, StepStatus::BlowUp);
      EXPECT_GE(report.link, 0);
      EXPECT_TRUE(s.parted.empty());
      EXPECT_EQ(s.position, before.position);
    }
  }
}

TEST(Breakage, AJerkBetweenTwoHoldsTearsBothSidesAndTheStepGoesOn) {
  // Both ends pinned and the middle node jerked 40 mm sideways in one 1 ms step: each half (25 mm)
  // would have to stretch to 47 mm at once, 89%, past the blow-up strain. Parting one link is not
  // enough: the step taken again fails on the other half, which the jerk stretches as much. Each
  // side parts (at the step's start) and the step goes on: Ok, three pieces, nothing stretched
  // after. The first link to part is the one last_break() reports.
  const ThreadModel model = five_centimetres(false);
  Simulator sim(model, SimulatorOptions{});
  ThreadState s = make_straight_state(model, Vec3::Zero(), Vec3::UnitX());
  const int last = model.node_count - 1, middle = last / 2;
  const std::vector<ControlNode> controls = {pin(0, s.position[0]), pin(middle, s.position[middle] + Vec3(0, 0.04, 0)),
                                             pin(last, s.position[last])};
  const StepReport report = sim.step(s, controls, 1e-3);
  ASSERT_EQ(report.status, StepStatus::Ok);
  ASSERT_EQ(s.parted.size(), 2u);
  EXPECT_LT(s.parted[0], middle);
  EXPECT_GE(s.parted[1], middle);
  EXPECT_TRUE(sim.last_break().link == s.parted[0] || sim.last_break().link == s.parted[1]);
  EXPECT_GT(sim.last_break().tension, 1.5 * model.breaking_load);
  for (int k = 0; k < 300; ++k) ASSERT_EQ(sim.step(s, controls, 1e-3).status, StepStatus::Ok) << "step " << k;
  EXPECT_EQ(s.parted.size(), 2u);
  EXPECT_LT(sim.max_strain(), 1e-3);
}

TEST(Breakage, WithBreakageOffOrNoBreakingLoadTheThreadHolds) {
  // The same pull taken 20% past the breaking extension (strain 40%, inside the 50% blow-up
  // limit): unbreakable, the thread stays whole and carries 1.2 T_b.
  for (const bool off : {true, false}) {
    ThreadModel model = five_centimetres(false);
    SimulatorOptions options;
    if (off) {
      options.breakage = false;
    } else {
      model.breaking_load = 0;
    }
    Simulator sim(model, options);
    ThreadState s = make_straight_state(model, Vec3::Zero(), Vec3::UnitX());
    const double past = 1.2 * 31.0 * model.total_length() / axial_stiffness(model);
    const Pull pull = pull_until_it_parts(sim, s, 0.02, static_cast<int>(past / 0.02e-3));
    EXPECT_LT(pull.breaks_at_step, 0);
    EXPECT_TRUE(s.parted.empty());
    EXPECT_NEAR(link_tension(model, s, 20), 1.2 * 31.0, 0.02 * 31.0);
  }
}

TEST(Breakage, ThreadTornAboveAStitchLeavesThePieceBelowInTheTissue) {
  // The thread rises along +z through a puncture at the origin (Coulomb friction mu = 0.3 and a
  // drag) and is drawn out along +x by node 0; its lower end (the last node) is anchored 30 mm
  // below, as a stitch's knot would hold it. The ring's friction takes part of the pull, so the
  // drawn part carries the most tension: it parts there, above the tissue. The piece below stays
  // in the puncture, now slack; the drawn piece goes on with the hand; nothing fails.
  ThreadMaterial material = lapknot::physics::testing::nylon(0.06, 49);
  ThreadModel model = make_model(material);
  model.terms.self_contact = model.terms.contact_projection = false;
  model.terms.twist = model.terms.twist_coupling = false;
  const int n = model.node_count, corner = 24;
  EnvironmentDefinition def;
  def.stitch.push_back(PunctureDefinition{});  // at the origin
  def.puncture_friction = 0.3;
  def.puncture_drag = 0.05;
  Environment env(def, model);
  ThreadState s = make_straight_state(model, Vec3(0.03, 0, 0), Vec3(-1, 0, 0));
  for (int i = corner; i < n; ++i) s.position[i] = Vec3(0, 0, -model.link_rest_length[0] * (i - corner));
  Simulator sim(model);
  Vec3 end = s.position[0];
  const Vec3 anchor = s.position[n - 1];
  int parted = -1;
  int k = 0;
  for (; k < 3000 && parted < 0; ++k) {
    end.x() += 0.02e-3;  // 20 mm/s
    const ControlNode controls[2] = {pin(0, end), pin(n - 1, anchor)};
    ASSERT_EQ(env.step(sim, s, controls, 1e-3).status, StepStatus::Ok) << "step " << k;
    parted = sim.last_break().link;
  }
  ASSERT_GE(parted, 0) << "never parted";
  EXPECT_LT(parted, corner - 1) << "parted below the tissue";
  ASSERT_TRUE(env.punctures()[0].holds_thread);
  // 0.5 s more: the hand draws its piece on, the piece in the tissue relaxes.
  for (int j = 0; j < 500; ++j) {
    end.x() += 0.02e-3;
    const ControlNode controls[2] = {pin(0, end), pin(n - 1, anchor)};
    ASSERT_EQ(env.step(sim, s, controls, 1e-3).status, StepStatus::Ok) << "step " << j << " after the tear";
  }
  EXPECT_TRUE(env.punctures()[0].holds_thread);
  double below = 0;
  for (int i = parted + 1; i + 1 < n; ++i) below = std::max(below, link_tension(model, s, i));
  EXPECT_LT(below, 1.0);                                             // slack (it was ~20 N)
  EXPECT_LT(sim.control_forces()[0].norm(), 0.5);                    // the hand feels its piece only
  EXPECT_GT(s.position[parted].x(), s.position[parted + 1].x() + 5e-3);  // the cut's ends apart
}
