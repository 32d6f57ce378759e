// The deformable pad (physics/src/pad_fem.cpp) against closed-form answers: uniaxial compression,
// a column under its own weight, a rigid rotation (the co-rotational property), damping, the slit
// drawn shut by a stitch and released, determinism, and bad material refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <numbers>

#include "lapknot/common/error.hpp"
#include "lapknot/physics/pad_fem.hpp"

using namespace lapknot::physics;

namespace {

// Haptic steps (1 ms) to let the stitched pad settle at each load, and to pull on it; fewer under
// ASan+UBSan, where a step costs about ten times as much.
#if defined(__SANITIZE_ADDRESS__)
constexpr int kSettleSteps = 80, kPullSteps = 60;
#else
constexpr int kSettleSteps = 200, kPullSteps = 150;
#endif

// An uncut square column, 10 x 10 mm, 20 mm tall, nearly free of Poisson effects (nu = 0.01), so the
// clamped base barely disturbs the uniaxial state that the closed forms assume.
PadFemDefinition column(double nu = 0.01) {
  PadFemDefinition d;
  d.slit_length = 0;
  d.half_width = 0.005;
  d.end_margin = 0.005;
  d.thickness = 0.02;
  d.cell_size = 0.0025;
  d.material.poisson_ratio = nu;
  d.gravity = Vec3::Zero();
  return d;
}

// Steps far longer than the pad's time constants: backward Euler then takes Newton steps towards the
// static equilibrium.
void settle_static(const PadFemModel& model, PadFemState& state, PadFemWorkspace& ws, int steps = 12) {
  for (int i = 0; i < steps; ++i) ASSERT_EQ(step_pad(model, state, ws, 1.0), PadStepStatus::ok);
}

std::vector<int> top_nodes(const PadFemModel& model) {
  std::vector<int> nodes;
  for (int n = 0; n < model.node_count(); ++n)
    if (std::abs(model.rest_position[n].z()) < 1e-12) nodes.push_back(n);
  return nodes;
}

double mean_top_sag(const PadFemModel& model, const PadFemState& state) {
  double sum = 0;
  const auto nodes = top_nodes(model);
  for (int n : nodes) sum += model.rest_position[n].z() - state.position[n].z();
  return sum / nodes.size();
}

}  // namespace

TEST(PadFem, MeshIsAClosedSurfaceHoldingTheBlocksVolume) {
  for (double slit : {0.0, 0.02}) {
    PadFemDefinition d;
    d.slit_length = slit;
    d.slit_opening = 0;
    const PadFemModel model = make_pad_fem_model(d);
    double volume = 0;
    for (double v : model.volume) volume += v;
    const double block = 2 * d.half_width * (d.slit_length + 2 * d.end_margin) * d.thickness;
    EXPECT_NEAR(volume, block, 1e-12 * block);
    EXPECT_NEAR(model.total_mass(), d.material.density * block, 1e-9 * d.material.density * block);
    // Watertight: every edge of the surface is met once in each direction.
    std::map<std::pair<int, int>, int> edges;
    for (const auto& t : model.surface)
      for (int a = 0; a < 3; ++a) ++edges[{t[a], t[(a + 1) % 3]}];
    for (const auto& [edge, count] : edges) {
      EXPECT_EQ(count, 1);
      EXPECT_EQ(edges.count({edge.second, edge.first}), 1u);
    }
    EXPECT_EQ(model.slit_pairs.empty(), slit == 0);
  }
}

TEST(PadFem, UniaxialCompressionMatchesYoungsModulus) {
  const PadFemModel model = make_pad_fem_model(column());
  PadFemState state = make_pad_fem_state(model);
  PadFemWorkspace ws(model);
  const double area = 1e-4, height = 0.02, strain = 0.01;
  const double pressure = model.definition.material.young_modulus * strain;  // sigma = E * strain
  // A uniform pressure on the top face as consistent nodal loads: a third of each triangle's share.
  std::vector<std::pair<std::array<int, 3>, double>> top;  // triangle, area
  double total = 0;
  for (const auto& t : model.surface) {
    const auto& x = model.rest_position;
    if (std::abs(x[t[0]].z()) + std::abs(x[t[1]].z()) + std::abs(x[t[2]].z()) > 1e-12) continue;
    top.emplace_back(t, 0.5 * (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).norm());
    total += top.back().second;
  }
  ASSERT_NEAR(total, area, 1e-15);
  for (int i = 0; i < 12; ++i) {
    for (const auto& [t, triangle] : top)
      for (int n : t) state.external_force[n] += Vec3(0, 0, -pressure * triangle / 3);
    ASSERT_EQ(step_pad(model, state, ws, 1.0), PadStepStatus::ok);
  }
  // F = E * strain * area: the measured strain under F = pressure * area is the applied one.
  const double measured_strain = mean_top_sag(model, state) / height;
  EXPECT_NEAR(measured_strain, strain, 0.005 * strain);
  const double force = model.definition.material.young_modulus * measured_strain * area;
  EXPECT_NEAR(force, pressure * area, 0.005 * pressure * area);
  // The base carries it.
  EXPECT_NEAR(pad_base_reaction(model, state).z(), pressure * area, 0.005 * pressure * area);
}

TEST(PadFem, ColumnUnderItsOwnWeightSagsAsTheClosedFormAndTheBaseCarriesItsWeight) {
  PadFemDefinition d = column();
  d.gravity = Vec3(0, 0, -9.81);
  const PadFemModel model = make_pad_fem_model(d);
  PadFemState state = make_pad_fem_state(model);
  PadFemWorkspace ws(model);
  settle_static(model, state, ws);
  const double weight = model.total_mass() * 9.81;
  const Vec3 reaction = pad_base_reaction(model, state);
  EXPECT_NEAR(reaction.z(), weight, 1e-6 * weight);
  EXPECT_NEAR(reaction.x(), 0, 1e-9 * weight);
  EXPECT_NEAR(reaction.y(), 0, 1e-9 * weight);
  // A bar fixed at its base under its own weight: top displacement rho g L^2 / (2 E).
  const double expected = d.material.density * 9.81 * d.thickness * d.thickness / (2 * d.material.young_modulus);
  EXPECT_NEAR(mean_top_sag(model, state), expected, 0.01 * expected);
}

TEST(PadFem, RigidRotationGivesNoElasticForceWhereTheLinearModelWouldPush) {
  const PadFemModel model = make_pad_fem_model(PadFemDefinition{});
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(0.9, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  std::vector<Vec3> moved;
  for (const Vec3& p : model.rest_position) moved.push_back(rotation * p + Vec3(0.01, -0.02, 0.005));
  std::vector<Vec3> corotated, linear;
  pad_elastic_forces(model, moved, PadRotation::corotated, corotated);
  pad_elastic_forces(model, moved, PadRotation::linear, linear);
  double largest_corotated = 0, largest_linear = 0;
  for (int n = 0; n < model.node_count(); ++n) {
    largest_corotated = std::max(largest_corotated, corotated[n].norm());
    largest_linear = std::max(largest_linear, linear[n].norm());
  }
  EXPECT_LT(largest_corotated, 1e-9);
  EXPECT_GT(largest_linear, 0.1);  // N: a rotation read as a strain
  // And a small stretch gives both the same force (co-rotation changes nothing near rest).
  std::vector<Vec3> stretched;
  for (const Vec3& p : model.rest_position) stretched.push_back(Vec3(p.x() * 1.001, p.y(), p.z()));
  pad_elastic_forces(model, stretched, PadRotation::corotated, corotated);
  pad_elastic_forces(model, stretched, PadRotation::linear, linear);
  for (int n = 0; n < model.node_count(); ++n) EXPECT_LT((corotated[n] - linear[n]).norm(), 1e-6);
}

TEST(PadFem, ElasticForcesAreMinusTheGradientOfTheElasticEnergy) {
  // With R from the polar decomposition, f = -R K (R^T x - X) is the exact gradient of
  // sum 1/2 u^T K u (the corotated linear energy): checked by central differences along random
  // directions, at a rotated, strained shape.
  const PadFemModel model = make_pad_fem_model(PadFemDefinition{});
  PadFemState state = make_pad_fem_state(model);
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(0.4, Vec3(1, -1, 2).normalized()).toRotationMatrix();
  uint64_t seed = 12345;
  auto uniform = [&seed] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(seed >> 11) / 9007199254740992.0 - 0.5;
  };
  for (Vec3& p : state.position) p = rotation * Vec3(1.05 * p.x(), p.y(), 0.97 * p.z()) + 2e-4 * Vec3(uniform(), uniform(), uniform());
  std::vector<Vec3> force;
  pad_elastic_forces(model, state.position, PadRotation::corotated, force);
  for (int trial = 0; trial < 4; ++trial) {
    std::vector<Vec3> direction(model.node_count());
    double predicted = 0;
    for (int n = 0; n < model.node_count(); ++n) {
      direction[n] = Vec3(uniform(), uniform(), uniform());
      predicted -= force[n].dot(direction[n]);
    }
    const double step = 1e-7;  // m
    PadFemState plus = state, minus = state;
    for (int n = 0; n < model.node_count(); ++n) {
      plus.position[n] += step * direction[n];
      minus.position[n] -= step * direction[n];
    }
    const double measured = (pad_energy(model, plus).elastic - pad_energy(model, minus).elastic) / (2 * step);
    EXPECT_NEAR(measured, predicted, 1e-5 * std::abs(predicted)) << trial;
  }
}

TEST(PadFem, PolarRotationIsAProperRotationEvenForAnInvertedElement) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Vec3(0.3, -1, 0.2).normalized()).toRotationMatrix();
  const Eigen::Matrix3d stretch = (Eigen::Matrix3d() << 1.2, 0.1, 0, 0.1, 0.9, 0.05, 0, 0.05, 1.1).finished();
  EXPECT_LT((polar_rotation(r * stretch) - r).norm(), 1e-12);
  const Eigen::Matrix3d inverted = r * Eigen::Vector3d(1, 1, -0.5).asDiagonal();
  const Eigen::Matrix3d q = polar_rotation(inverted);
  EXPECT_NEAR(q.determinant(), 1, 1e-12);
  EXPECT_LT((q.transpose() * q - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(PadFem, EnergyDecreasesUnderDampingWithNoLoad) {
  PadFemDefinition d;
  d.gravity = Vec3::Zero();
  const PadFemModel model = make_pad_fem_model(d);
  PadFemState state = make_pad_fem_state(model);
  PadFemWorkspace ws(model);
  // A swirl of the top of the pad, still at the base.
  for (int n = 0; n < model.node_count(); ++n) {
    const Vec3& p = model.rest_position[n];
    const double height = (p.z() + d.thickness) / d.thickness;
    state.velocity[n] = model.fixed[n] ? Vec3(Vec3::Zero()) : Vec3(Vec3(-p.y(), p.x(), 0.2 * p.x()) * 20 * height);
  }
  const double initial = pad_energy(model, state).total();
  ASSERT_GT(initial, 0);
  double previous = initial;
  for (int i = 0; i < 300; ++i) {
    ASSERT_EQ(step_pad(model, state, ws, 1e-3), PadStepStatus::ok);
    const double energy = pad_energy(model, state).total();
    EXPECT_LE(energy, previous * (1 + 1e-9) + 1e-12 * initial) << "step " << i;
    previous = energy;
  }
  EXPECT_LT(previous, 1e-3 * initial);
}

namespace {

struct Stitch {
  explicit Stitch(const PadFemDefinition& definition = PadFemDefinition{}) : model(make_pad_fem_model(definition)) {}
  PadFemModel model;
  PadFemState state = make_pad_fem_state(model);
  PadFemWorkspace ws{model};
  int minus = state.add_puncture(model, Vec3(-0.004, 0, -0.001));
  int plus = state.add_puncture(model, Vec3(0.004, 0, -0.001));

  // Pulls the two punctures towards each other (F each, N) for `steps` haptic steps.
  void pull(double force, int steps) {
    for (int i = 0; i < steps; ++i) {
      state.apply_force(model, minus, force * model.normal_W);
      state.apply_force(model, plus, -force * model.normal_W);
      ASSERT_EQ(step_pad(model, state, ws, 1e-3), PadStepStatus::ok);
    }
  }
  double gap() const { return slit_gap_mm(model, state, Vec3::Zero()); }
};

}  // namespace

TEST(PadFem, PuncturesSitWhereTheyWereMadeAndMoveWithTheTissue) {
  Stitch s;
  EXPECT_LT((s.state.position_of(s.model, s.minus) - Vec3(-0.004, 0, -0.001)).norm(), 1e-12);
  EXPECT_LT((s.state.position_of(s.model, s.plus) - Vec3(0.004, 0, -0.001)).norm(), 1e-12);
  s.pull(0.5, kPullSteps);
  const Vec3 minus = s.state.position_of(s.model, s.minus), plus = s.state.position_of(s.model, s.plus);
  EXPECT_GT(minus.x() - (-0.004), 1e-4);  // m: drawn towards the slit
  EXPECT_LT(plus.x() - 0.004, -1e-4);
  EXPECT_THROW(s.state.add_puncture(s.model, Vec3(0.05, 0, -0.001)), lapknot::BugError);
}

TEST(PadFem, StitchDrawsTheSlitShutMonotonicallyAndReleaseReopensItToTheRestGap) {
  Stitch s;
  const int settle = kSettleSteps;
  s.pull(0, settle);
  const double rest = s.gap();
  std::printf("rest gap %.4f mm\n", rest);
  EXPECT_NEAR(rest, 2.0, 0.1);  // mm: the rest opening, barely changed by the pad's weight
  double previous = rest;
  for (double force : {0.05, 0.1, 0.2, 0.3, 0.4, 0.8, 1.6}) {
    s.pull(force, settle);
    const double gap = s.gap();
    std::printf("closing force %.2f N: gap %.4f mm\n", force, gap);
    EXPECT_LE(gap, previous + 1e-9) << force << " N";
    previous = gap;
  }
  EXPECT_LT(std::abs(previous), 0.1);  // mm: shut, the faces pressed together but not through
  s.pull(0, 2 * settle);
  std::printf("released: gap %.4f mm\n", s.gap());
  EXPECT_NEAR(s.gap(), rest, 1e-3);  // mm: back to the rest gap
}

TEST(PadFem, ASlitAlongAnotherDirectionIsTheSamePadTurned) {
  // The default slit runs along y; this one along x, centred elsewhere: the pad turned by -90 deg
  // about z and moved, so the same stitch, turned, gives the same gap.
  PadFemDefinition turned_definition;
  turned_definition.slit_direction = Vec3(1, 0, 0);
  turned_definition.slit_centre = Vec3(0.003, -0.002, 0.001);
  Stitch straight;
  Stitch turned(turned_definition);
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(-std::numbers::pi / 2, Vec3::UnitZ()).toRotationMatrix();
  ASSERT_EQ(straight.model.node_count(), turned.model.node_count());
  for (int n = 0; n < straight.model.node_count(); ++n) {
    const Vec3 expected = turn * straight.model.rest_position[n] + turned_definition.slit_centre;
    ASSERT_LT((turned.model.rest_position[n] - expected).norm(), 1e-12) << n;
  }
  EXPECT_LT((turned.model.normal_W - turn * straight.model.normal_W).norm(), 1e-15);
  turned.state.punctures.clear();
  turned.minus = turned.state.add_puncture(turned.model, turn * Vec3(-0.004, 0, -0.001) + turned_definition.slit_centre);
  turned.plus = turned.state.add_puncture(turned.model, turn * Vec3(0.004, 0, -0.001) + turned_definition.slit_centre);
  straight.pull(0.2, kPullSteps);
  turned.pull(0.2, kPullSteps);
  EXPECT_NEAR(slit_gap_mm(turned.model, turned.state, turned_definition.slit_centre), straight.gap(), 1e-6);
}

TEST(PadFem, SameInputsGiveTheSameBitsWithEitherSolverAndTheSolversAgree) {
  auto run = [](PadSolver solver) {
    PadFemDefinition d;
    d.solver = solver;
    Stitch s(d);
    for (int i = 0; i < 100; ++i) s.pull(0.01 * i, 1);
    return s.state.position;
  };
  for (PadSolver solver : {PadSolver::ldlt, PadSolver::conjugate_gradient}) {
    const auto first = run(solver), second = run(solver);
    ASSERT_EQ(first.size(), second.size());
    EXPECT_EQ(std::memcmp(first.data(), second.data(), first.size() * sizeof(Vec3)), 0);
  }
  const auto ldlt = run(PadSolver::ldlt), cg = run(PadSolver::conjugate_gradient);
  double largest = 0;
  for (std::size_t n = 0; n < ldlt.size(); ++n) largest = std::max(largest, (ldlt[n] - cg[n]).norm());
  EXPECT_LT(largest, 1e-8);  // m
}

TEST(PadFem, BadMaterialIsRefusedNamingTheFieldAndItsRange) {
  auto message = [](PadFemDefinition d) {
    try {
      make_pad_fem_model(d, "scene.json");
    } catch (const lapknot::InputError& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  for (double e : {0.0, -5.0, std::nan("")}) {
    PadFemDefinition d;
    d.material.young_modulus = e;
    const std::string text = message(d);
    EXPECT_NE(text.find("scene.json: material.young_modulus: must be > 0 Pa"), std::string::npos) << text;
  }
  for (double nu : {0.0, 0.5, 0.6, -0.2}) {
    PadFemDefinition d;
    d.material.poisson_ratio = nu;
    const std::string text = message(d);
    EXPECT_NE(text.find("material.poisson_ratio: must be in (0, 0.5)"), std::string::npos) << text;
  }
  PadFemDefinition d;
  d.material.density = 0;
  EXPECT_NE(message(d).find("material.density"), std::string::npos);
  d = PadFemDefinition{};
  d.slit_opening = 0.01;
  EXPECT_NE(message(d).find("slit_opening: must be in [0, "), std::string::npos);
  EXPECT_EQ(message(PadFemDefinition{}), "accepted");
}
