// Force kernels against finite differences of their energies and against hand-computed cases.
#include "lapknot/physics/forces.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

using namespace lapknot::physics;
using namespace lapknot::physics::forces;
using Mat3 = Eigen::Matrix3d;

namespace {
// Central differences with step 1e-7 of a length 1e-3 problem: truncation ~ (1e-7)^2 relative,
// rounding ~ 1e-16 / 1e-7 relative: gradients agree to ~1e-7 relative, so 1e-5 is a safe bound.
constexpr double kStep = 1e-7;

Vec3 random_vec(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-1, 1);
  return scale * Vec3(u(rng), u(rng), u(rng));
}

template <typename Energy>
Vec3 numeric_gradient(Energy energy, Vec3 x) {
  Vec3 g;
  for (int d = 0; d < 3; ++d) {
    Vec3 p = x, m = x;
    p[d] += kStep;
    m[d] -= kStep;
    g[d] = (energy(p) - energy(m)) / (2 * kStep);
  }
  return g;
}
}  // namespace

TEST(Stretch, HandComputedCase) {
  // A link of rest length 1 stretched to 2 along x with k = 3: force on b is -3 along x.
  const auto r = stretch(Vec3(0, 0, 0), Vec3(2, 0, 0), 1.0, 3.0);
  EXPECT_DOUBLE_EQ(r.energy, 1.5);
  EXPECT_NEAR((r.force_on_b - Vec3(-3, 0, 0)).norm(), 0, 1e-15);
  // Stiffness: k along the link, tension / length = 1.5 across it.
  EXPECT_NEAR(r.stiffness(0, 0), 3.0, 1e-15);
  EXPECT_NEAR(r.stiffness(1, 1), 1.5, 1e-15);
}

TEST(Stretch, ForceIsMinusGradientOfEnergy) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec3 a = random_vec(rng, 1e-3), b = random_vec(rng, 1e-3);
    const double rest = 1e-3 * (0.5 + trial / 50.0);
    auto energy = [&](const Vec3& xb) { return stretch(a, xb, rest, 2e4).energy; };
    const Vec3 g = numeric_gradient(energy, b);
    const Vec3 f = stretch(a, b, rest, 2e4).force_on_b;
    EXPECT_LT((f + g).norm(), 1e-5 * std::max(1e-12, g.norm())) << trial;
  }
}

TEST(Stretch, StiffnessMatchesHessianUnderTensionAndIsPsdUnderCompression) {
  const Vec3 a(0, 0, 0), b(1.2e-3, 0.3e-3, -0.1e-3);
  const double rest = 1e-3, k = 1e4;
  const auto r = stretch(a, b, rest, k);
  // Under tension the clamped Hessian is the exact one: compare with differences of the force.
  for (int d = 0; d < 3; ++d) {
    Vec3 p = b, m = b;
    p[d] += kStep;
    m[d] -= kStep;
    const Vec3 column = -(stretch(a, p, rest, k).force_on_b - stretch(a, m, rest, k).force_on_b) / (2 * kStep);
    EXPECT_LT((column - r.stiffness.col(d)).norm(), 1e-5 * r.stiffness.norm());
  }
  const auto compressed = stretch(a, Vec3(0.5e-3, 0, 0), rest, k);
  Eigen::SelfAdjointEigenSolver<Mat3> eig(compressed.stiffness);
  EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-9);
}

TEST(Bend, HandComputedRightAngle) {
  // Unit links at a right angle: energy k (1 - cos 90) = k.
  const auto r = bend(Vec3(-1, 0, 0), Vec3(0, 0, 0), Vec3(0, 1, 0), 2.0);
  EXPECT_NEAR(r.energy, 2.0, 1e-14);
  // Internal forces sum to zero.
  EXPECT_LT((r.force[0] + r.force[1] + r.force[2]).norm(), 1e-14);
  // Straight: no energy, no force.
  const auto s = bend(Vec3(-1, 0, 0), Vec3(0, 0, 0), Vec3(1, 0, 0), 2.0);
  EXPECT_EQ(s.energy, 0);
  EXPECT_LT(s.force[1].norm(), 1e-15);
}

TEST(Bend, ForcesAreMinusGradientOfEnergy) {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    Vec3 x[3] = {random_vec(rng, 1e-3), random_vec(rng, 1e-3), random_vec(rng, 1e-3)};
    const double k = 1e-4;
    const auto r = bend(x[0], x[1], x[2], k);
    for (int node = 0; node < 3; ++node) {
      auto energy = [&](const Vec3& moved) {
        Vec3 y[3] = {x[0], x[1], x[2]};
        y[node] = moved;
        return bend(y[0], y[1], y[2], k).energy;
      };
      const Vec3 g = numeric_gradient(energy, x[node]);
      EXPECT_LT((r.force[node] + g).norm(), 1e-5 * std::max(1e-12, g.norm())) << trial << " node " << node;
    }
  }
}

TEST(Bend, SmallAngleEnergyIsHalfKAngleSquared) {
  // k (1 - cos a) = k a^2 / 2 (1 - a^2 / 12 + ...): at a = 0.05 rad they agree to 0.03%.
  const double angle = 0.05;
  const auto r = bend(Vec3(-1, 0, 0), Vec3(0, 0, 0), Vec3(std::cos(angle), std::sin(angle), 0), 1.0);
  EXPECT_NEAR(r.energy / (0.5 * angle * angle), 1.0, 3e-4);
}

TEST(Bend, GaussNewtonStiffnessIsFullRankAcrossAStraightThread) {
  const auto r = bend(Vec3(-1, 0, 0), Vec3(0, 0, 0), Vec3(1, 0, 0), 1.0);
  Eigen::Matrix<double, 9, 9> h;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) h.block<3, 3>(3 * a, 3 * b) = r.jacobian[a].transpose() * r.jacobian[b];
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(h);
  EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-12);
  // Two bending directions (y and z) have stiffness: rank 2 at a straight configuration.
  int positive = 0;
  for (int i = 0; i < 9; ++i) positive += eig.eigenvalues()[i] > 1e-9;
  EXPECT_EQ(positive, 2);
}

TEST(Contact, ForceIsMinusDerivativeOfPotential) {
  const double diameter = 2e-4, k_c = 0.05, k_o = 10 / diameter;
  for (double distance : {1e-4, 2e-4, 3e-4}) {
    const double e_plus = contact(distance + kStep * 1e-3, diameter, k_c, k_o).energy;
    const double e_minus = contact(distance - kStep * 1e-3, diameter, k_c, k_o).energy;
    const double numeric = -(e_plus - e_minus) / (2 * kStep * 1e-3);
    EXPECT_NEAR(contact(distance, diameter, k_c, k_o).magnitude / numeric, 1.0, 1e-5);
  }
  // At touching the force is kappa_c, the paper's exp(0) case.
  EXPECT_DOUBLE_EQ(contact(diameter, diameter, k_c, k_o).magnitude, k_c);
}

TEST(Contact, ClosestPointsOfCrossingAndParallelSegments) {
  const auto crossing = closest_points(Vec3(-1, 0, 0), Vec3(1, 0, 0), Vec3(0.5, -1, 2), Vec3(0.5, 1, 2));
  EXPECT_NEAR(crossing.distance, 2.0, 1e-14);
  EXPECT_NEAR(crossing.s, 0.75, 1e-14);
  EXPECT_NEAR(crossing.t, 0.5, 1e-14);
  const auto parallel = closest_points(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, 1, 0), Vec3(2, 1, 0));
  EXPECT_NEAR(parallel.distance, 1.0, 1e-14);
  const auto apart = closest_points(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(3, 0, 0), Vec3(4, 1, 0));
  EXPECT_NEAR(apart.distance, 2.0, 1e-14);
  EXPECT_EQ(apart.s, 1.0);
  EXPECT_EQ(apart.t, 0.0);
}

TEST(TwistCoupling, VanishesWhenStraightAndIsPerpendicularToTheBendPlane) {
  EXPECT_EQ(twist_coupling(Vec3(1, 0, 0), Vec3(2, 0, 0), 0.3, 1.0, 1.0).norm(), 0.0);
  const Vec3 f = twist_coupling(Vec3(1, 0, 0), Vec3(0, 1, 0), 0.5, 2.0, 0.5);
  // sin 90 = 1: magnitude k * twist / l = 2, along (0,1,0) x (1,0,0) = -z.
  EXPECT_NEAR((f - Vec3(0, 0, -2)).norm(), 0, 1e-14);
}
