#pragma once
// The implicit integrator's position system, stored as 3x3 blocks: node i couples only with nodes
// i-2..i+2 (bending), so the symmetric matrix is block-banded with block half-bandwidth 2. A block
// Cholesky factorisation on fixed-size Eigen blocks costs O(n) with small constants and needs no
// allocation after construction. (BandedSpd is the scalar version, used for torsion and tests.)
#include <Eigen/Core>
#include <vector>

namespace lapknot::physics {

class BlockBandedSpd {
 public:
  using Block = Eigen::Matrix3d;
  using Vec = Eigen::Vector3d;
  static constexpr int kBandwidth = 2;  // blocks below the diagonal

  BlockBandedSpd() = default;
  explicit BlockBandedSpd(int block_count);

  int block_count() const { return n_; }
  void set_zero();
  // Adds m to block (i, j), |i - j| <= 2; for i != j the transpose lands in (j, i) implicitly.
  // For i == j, m must be symmetric.
  void add(int i, int j, const Block& m) {
    if (i >= j) {
      blocks_[index(i, i - j)] += m;
    } else {
      blocks_[index(j, j - i)] += m.transpose();
    }
  }
  void add_diagonal(int i, double v) { blocks_[index(i, 0)].diagonal().array() += v; }
  const Block& block(int i, int d) const { return blocks_[index(i, d)]; }  // A(i, i - d)
  // Replaces block row and column i by the identity (Dirichlet unknowns).
  void pin(int i);

  bool factorize();               // false when a pivot block is not positive definite
  void solve(Vec* b) const;       // in place, after factorize()
  // The same solve for a right-hand side that is zero before block `first`, when only blocks
  // `lowest` and above of the answer are wanted: the forward pass starts at `first` and the
  // backward pass stops at `lowest` (blocks below it are left unsolved). Bit for bit what solve()
  // gives for those blocks: the skipped terms are products with zeros.
  void solve_window(Vec* b, int first, int lowest) const;
  // solve_window for `count` right-hand sides at once (each bit for bit as alone): one pass over
  // the factors, with independent chains of work for the processor to overlap.
  static constexpr int kMaxColumns = 4;
  void solve_window(Vec* const* b, int count, int first, int lowest) const;
  void multiply(const Vec* x, Vec* y) const;  // y = A x, before factorize()

 private:
  static std::size_t index(int i, int d) { return static_cast<std::size_t>(i) * (kBandwidth + 1) + d; }
  int n_ = 0;
  std::vector<Block> blocks_;   // A(i, i - d) for d = 0..2, then L in place
  std::vector<Block> inverse_;  // n: L(i, i)^-1 (lower triangular), so solves are products
};

}  // namespace lapknot::physics
