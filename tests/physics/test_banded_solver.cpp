#include "lapknot/physics/banded_solver.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

using lapknot::physics::BandedSpd;

TEST(BandedSpd, SolvesLikeADenseCholesky) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int p : {1, 3, 8}) {
    const int n = 60;
    BandedSpd band(n, p);
    Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(n, n);
    // A random banded matrix made diagonally dominant, hence SPD.
    for (int i = 0; i < n; ++i) {
      for (int j = std::max(0, i - p); j < i; ++j) {
        const double v = u(rng);
        band.add(i, j, v);
        dense(i, j) += v;
        dense(j, i) += v;
      }
    }
    for (int i = 0; i < n; ++i) {
      const double d = 2.0 * p + 1 + u(rng);
      band.add(i, i, d);
      dense(i, i) += d;
    }
    Eigen::VectorXd b = Eigen::VectorXd::Random(n);
    Eigen::VectorXd y(n);
    band.multiply(b.data(), y.data());
    EXPECT_LT((dense * b - y).norm(), 1e-12 * y.norm());
    Eigen::VectorXd x = b;
    ASSERT_TRUE(band.factorize());
    band.solve(x.data());
    const Eigen::VectorXd reference = dense.llt().solve(b);
    EXPECT_LT((x - reference).norm(), 1e-12 * reference.norm()) << "bandwidth " << p;
  }
}

TEST(BandedSpd, RefusesAnIndefiniteMatrix) {
  BandedSpd band(3, 1);
  band.add(0, 0, 1);
  band.add(1, 1, 1);
  band.add(2, 2, 1);
  band.add(1, 0, 2);  // [[1,2],[2,1]] block is indefinite
  EXPECT_FALSE(band.factorize());
}

TEST(BandedSpd, PinMakesAUnitRow) {
  BandedSpd band(4, 2);
  for (int i = 0; i < 4; ++i) band.add(i, i, 4);
  band.add(2, 1, 1);
  band.add(3, 1, 1);
  band.pin(1);
  EXPECT_EQ(band.get(1, 1), 1);
  EXPECT_EQ(band.get(2, 1), 0);
  EXPECT_EQ(band.get(3, 1), 0);
  EXPECT_EQ(band.get(2, 2), 4);
}
