#pragma once
// A symmetric positive definite banded matrix with in-place Cholesky factorisation.
//
// The implicit integrator's system couples each node only with nodes up to two links away
// (bending), so in node order its matrix is banded: half-bandwidth 8 for 3 unknowns per node.
// Factorising costs O(n p^2) and needs no allocation after construction, which is what a haptic
// step needs. Storage: row i keeps A(i, i - j) for j = 0..p in band_[i * (p + 1) + j].
#include <cstddef>
#include <vector>

namespace lapknot::physics {

class BandedSpd {
 public:
  BandedSpd() = default;
  BandedSpd(int size, int half_bandwidth);

  int size() const { return size_; }
  int half_bandwidth() const { return p_; }

  void set_zero();
  // Adds v to A(i, j) (and, by symmetry, A(j, i)); requires |i - j| <= half_bandwidth.
  void add(int i, int j, double v) {
    if (i < j) std::swap(i, j);
    band_[static_cast<std::size_t>(i) * (p_ + 1) + (i - j)] += v;
  }
  double get(int i, int j) const {
    if (i < j) std::swap(i, j);
    if (i - j > p_) return 0;
    return band_[static_cast<std::size_t>(i) * (p_ + 1) + (i - j)];
  }
  // Replaces row and column i by the unit row (a Dirichlet unknown).
  void pin(int i);

  // In-place Cholesky A = L L^T. Returns false (matrix left partly factorised) when a pivot is not
  // positive, which for our systems means a bug or a non-finite input.
  bool factorize();
  // Solves L L^T x = b in place (after factorize()).
  void solve(double* b) const;
  // y = A x for the unfactorised matrix (used by tests).
  void multiply(const double* x, double* y) const;

 private:
  double& at(int i, int j) { return band_[static_cast<std::size_t>(i) * (p_ + 1) + (i - j)]; }
  double at(int i, int j) const { return band_[static_cast<std::size_t>(i) * (p_ + 1) + (i - j)]; }
  int size_ = 0, p_ = 0;
  std::vector<double> band_;
};

}  // namespace lapknot::physics
