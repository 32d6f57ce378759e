#include "lapknot/physics/banded_solver.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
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

#include "lapknot/physics/block_banded_solver.hpp"

using lapknot::physics::BlockBandedSpd;

TEST(BlockBandedSpd, SolvesLikeADenseCholeskyAndPinsRows) {
  std::mt19937 rng(4);
  const int n = 30;
  BlockBandedSpd band(n);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  // A sum of random PSD "element" matrices over 3 consecutive nodes plus a mass diagonal: the
  // structure the integrator assembles.
  for (int e = 0; e + 2 < n; ++e) {
    Eigen::Matrix<double, 9, 9> r = Eigen::Matrix<double, 9, 9>::Random();
    const Eigen::Matrix<double, 9, 9> k = r * r.transpose();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b <= a; ++b) {
        band.add(e + a, e + b, k.block<3, 3>(3 * a, 3 * b));
        dense.block<3, 3>(3 * (e + a), 3 * (e + b)) += k.block<3, 3>(3 * a, 3 * b);
        if (a != b) dense.block<3, 3>(3 * (e + b), 3 * (e + a)) += k.block<3, 3>(3 * a, 3 * b).transpose();
      }
  }
  for (int i = 0; i < n; ++i) {
    band.add_diagonal(i, 0.5);
    dense.block<3, 3>(3 * i, 3 * i) += 0.5 * Eigen::Matrix3d::Identity();
  }
  std::vector<Eigen::Vector3d> x(n), y(n);
  Eigen::VectorXd flat(3 * n);
  for (int i = 0; i < n; ++i) {
    x[i] = Eigen::Vector3d::Random();
    flat.segment<3>(3 * i) = x[i];
  }
  band.multiply(x.data(), y.data());
  const Eigen::VectorXd reference_product = dense * flat;
  for (int i = 0; i < n; ++i) EXPECT_LT((y[i] - reference_product.segment<3>(3 * i)).norm(), 1e-10);
  ASSERT_TRUE(band.factorize());
  band.solve(x.data());
  const Eigen::VectorXd reference = dense.llt().solve(flat);
  for (int i = 0; i < n; ++i) EXPECT_LT((x[i] - reference.segment<3>(3 * i)).norm(), 1e-9 * reference.norm());

  BlockBandedSpd pinned(4);
  for (int i = 0; i < 4; ++i) pinned.add_diagonal(i, 2);
  pinned.add(2, 1, Eigen::Matrix3d::Ones());
  pinned.pin(1);
  EXPECT_TRUE(pinned.block(1, 0).isIdentity());
  EXPECT_TRUE(pinned.block(2, 1).isZero());
}

TEST(BlockBandedSpd, WindowedSolvesGiveTheWholeSolvesBitsWhereTheyAreWanted) {
  // The friction stage's Delassus columns (simulator.cpp): right-hand sides zero before block
  // `first`, wanted from block `lowest` up. One at a time and four at once, the windowed solve
  // must give exactly (==, not nearly) what the whole solve gives there: the physics' bits, and so
  // every scripted tie, depend on it.
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  const int n = 40;
  BlockBandedSpd band(n);
  for (int e = 0; e + 2 < n; ++e) {
    Eigen::Matrix<double, 9, 9> r;
    for (int i = 0; i < 81; ++i) r(i / 9, i % 9) = u(rng);
    const Eigen::Matrix<double, 9, 9> k = r * r.transpose();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b <= a; ++b) band.add(e + a, e + b, k.block<3, 3>(3 * a, 3 * b));
  }
  for (int i = 0; i < n; ++i) band.add_diagonal(i, 1e-3);
  band.pin(7);
  ASSERT_TRUE(band.factorize());
  const int lowest = 5;
  std::vector<std::vector<Eigen::Vector3d>> whole, windowed;
  std::vector<int> firsts = {5, 12, 20, 33};
  for (const int first : firsts) {
    std::vector<Eigen::Vector3d> b(n, Eigen::Vector3d::Zero());
    for (int j = first; j < first + 4 && j < n; ++j) b[j] = Eigen::Vector3d(u(rng), u(rng), u(rng));
    std::vector<Eigen::Vector3d> w = b;
    for (int i = 0; i < lowest; ++i) w[i] = Eigen::Vector3d::Constant(std::nan(""));  // never read
    whole.push_back(b);
    windowed.push_back(w);
  }
  std::vector<std::vector<Eigen::Vector3d>> alone = windowed;
  for (std::size_t c = 0; c < firsts.size(); ++c) {
    band.solve(whole[c].data());
    band.solve_window(alone[c].data(), firsts[c], lowest);
  }
  Eigen::Vector3d* columns[4] = {windowed[0].data(), windowed[1].data(), windowed[2].data(), windowed[3].data()};
  band.solve_window(columns, 4, lowest, lowest);
  for (std::size_t c = 0; c < firsts.size(); ++c) {
    for (int i = lowest; i < n; ++i) {
      EXPECT_TRUE(alone[c][i] == whole[c][i]) << "column " << c << " block " << i;
      EXPECT_TRUE(windowed[c][i] == whole[c][i]) << "column " << c << " block " << i << " (four at once)";
    }
  }
}
