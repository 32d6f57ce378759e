#include "lapknot/physics/block_banded_solver.hpp"

#include <algorithm>

namespace lapknot::physics {

BlockBandedSpd::BlockBandedSpd(int block_count)
    : n_(block_count),
      blocks_(static_cast<std::size_t>(block_count) * (kBandwidth + 1), Block::Zero()),
      inverse_(static_cast<std::size_t>(block_count), Block::Zero()) {}

void BlockBandedSpd::set_zero() {
  for (auto& b : blocks_) b.setZero();
}

void BlockBandedSpd::pin(int i) {
  for (int d = 1; d <= kBandwidth; ++d) {
    if (i - d >= 0) blocks_[index(i, d)].setZero();
    if (i + d < n_) blocks_[index(i + d, d)].setZero();
  }
  blocks_[index(i, 0)].setIdentity();
}

bool BlockBandedSpd::factorize() {
  for (int i = 0; i < n_; ++i) {
    // Off-diagonal blocks L(i, j), j = i-2, i-1, in that order.
    for (int d = kBandwidth; d >= 1; --d) {
      const int j = i - d;
      if (j < 0) continue;
      Block s = blocks_[index(i, d)];
      // k runs over columns both rows i and j have: i-2 <= k < j.
      for (int k = std::max(0, i - kBandwidth); k < j; ++k) {
        s.noalias() -= blocks_[index(i, i - k)] * blocks_[index(j, j - k)].transpose();
      }
      // L(i, j) = s L(j, j)^-T
      blocks_[index(i, d)].noalias() = s * inverse_[j].transpose();
    }
    Block s = blocks_[index(i, 0)];
    for (int d = 1; d <= kBandwidth && i - d >= 0; ++d) s.noalias() -= blocks_[index(i, d)] * blocks_[index(i, d)].transpose();
    // 3x3 Cholesky by hand (Eigen's LLT would report failure only through info()).
    Block l = Block::Zero();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c <= r; ++c) {
        double v = s(r, c);
        for (int k = 0; k < c; ++k) v -= l(r, k) * l(c, k);
        if (r == c) {
          if (!(v > 0)) return false;
          l(r, r) = std::sqrt(v);
        } else {
          l(r, c) = v / l(c, c);
        }
      }
    }
    blocks_[index(i, 0)] = l;
    // Inverse of the lower-triangular 3x3 factor, by forward substitution on the identity.
    Block inv = Block::Zero();
    for (int c = 0; c < 3; ++c) {
      for (int r = c; r < 3; ++r) {
        double v = r == c ? 1.0 : 0.0;
        for (int k = c; k < r; ++k) v -= l(r, k) * inv(k, c);
        inv(r, c) = v / l(r, r);
      }
    }
    inverse_[i] = inv;
  }
  return true;
}

void BlockBandedSpd::solve(Vec* b) const {
  for (int i = 0; i < n_; ++i) {
    Vec s = b[i];
    for (int d = 1; d <= kBandwidth && i - d >= 0; ++d) s.noalias() -= blocks_[index(i, d)] * b[i - d];
    b[i].noalias() = inverse_[i] * s;
  }
  for (int i = n_ - 1; i >= 0; --i) {
    Vec s = b[i];
    for (int d = 1; d <= kBandwidth && i + d < n_; ++d) s.noalias() -= blocks_[index(i + d, d)].transpose() * b[i + d];
    b[i].noalias() = inverse_[i].transpose() * s;
  }
}

void BlockBandedSpd::solve_window(Vec* b, int first, int lowest) const {
  first = std::max(0, first);
  lowest = std::max(0, lowest);
  for (int i = first; i < n_; ++i) {
    Vec s = b[i];
    for (int d = 1; d <= kBandwidth && i - d >= first; ++d) s.noalias() -= blocks_[index(i, d)] * b[i - d];
    b[i].noalias() = inverse_[i] * s;
  }
  for (int i = n_ - 1; i >= lowest; --i) {
    Vec s = b[i];
    for (int d = 1; d <= kBandwidth && i + d < n_; ++d) s.noalias() -= blocks_[index(i + d, d)].transpose() * b[i + d];
    b[i].noalias() = inverse_[i].transpose() * s;
  }
}

void BlockBandedSpd::solve_window(Vec* const* b, int count, int first, int lowest) const {
  first = std::max(0, first);
  lowest = std::max(0, lowest);
  count = std::min(count, kMaxColumns);
  for (int i = first; i < n_; ++i) {
    const int reach = std::min(kBandwidth, i - first);
    for (int r = 0; r < count; ++r) {
      Vec s = b[r][i];
      for (int d = 1; d <= reach; ++d) s.noalias() -= blocks_[index(i, d)] * b[r][i - d];
      b[r][i].noalias() = inverse_[i] * s;
    }
  }
  for (int i = n_ - 1; i >= lowest; --i) {
    const int reach = std::min(kBandwidth, n_ - 1 - i);
    for (int r = 0; r < count; ++r) {
      Vec s = b[r][i];
      for (int d = 1; d <= reach; ++d) s.noalias() -= blocks_[index(i + d, d)].transpose() * b[r][i + d];
      b[r][i].noalias() = inverse_[i].transpose() * s;
    }
  }
}

void BlockBandedSpd::multiply(const Vec* x, Vec* y) const {
  for (int i = 0; i < n_; ++i) y[i] = blocks_[index(i, 0)] * x[i];
  for (int i = 0; i < n_; ++i) {
    for (int d = 1; d <= kBandwidth && i - d >= 0; ++d) {
      y[i] += blocks_[index(i, d)] * x[i - d];
      y[i - d] += blocks_[index(i, d)].transpose() * x[i];
    }
  }
}

}  // namespace lapknot::physics
