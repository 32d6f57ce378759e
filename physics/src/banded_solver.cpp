#include "lapknot/physics/banded_solver.hpp"

#include <algorithm>
#include <cmath>

namespace lapknot::physics {

BandedSpd::BandedSpd(int size, int half_bandwidth)
    : size_(size), p_(half_bandwidth), band_(static_cast<std::size_t>(size) * (half_bandwidth + 1), 0.0) {}

void BandedSpd::set_zero() { std::fill(band_.begin(), band_.end(), 0.0); }

void BandedSpd::pin(int i) {
  for (int j = std::max(0, i - p_); j < i; ++j) at(i, j) = 0;
  for (int k = i + 1; k <= std::min(size_ - 1, i + p_); ++k) at(k, i) = 0;
  at(i, i) = 1;
}

bool BandedSpd::factorize() {
  for (int i = 0; i < size_; ++i) {
    const int j0 = std::max(0, i - p_);
    for (int j = j0; j <= i; ++j) {
      double s = at(i, j);
      // L(i, k) L(j, k) over the columns both rows have in the band.
      for (int k = std::max(j0, j - p_); k < j; ++k) s -= at(i, k) * at(j, k);
      if (j == i) {
        if (!(s > 0)) return false;
        at(i, i) = std::sqrt(s);
      } else {
        at(i, j) = s / at(j, j);
      }
    }
  }
  return true;
}

void BandedSpd::solve(double* b) const {
  for (int i = 0; i < size_; ++i) {  // L y = b
    double s = b[i];
    for (int k = std::max(0, i - p_); k < i; ++k) s -= at(i, k) * b[k];
    b[i] = s / at(i, i);
  }
  for (int i = size_ - 1; i >= 0; --i) {  // L^T x = y
    double s = b[i];
    for (int k = i + 1; k <= std::min(size_ - 1, i + p_); ++k) s -= at(k, i) * b[k];
    b[i] = s / at(i, i);
  }
}

void BandedSpd::multiply(const double* x, double* y) const {
  for (int i = 0; i < size_; ++i) y[i] = 0;
  for (int i = 0; i < size_; ++i) {
    y[i] += at(i, i) * x[i];
    for (int j = std::max(0, i - p_); j < i; ++j) {
      y[i] += at(i, j) * x[j];
      y[j] += at(i, j) * x[i];
    }
  }
}

}  // namespace lapknot::physics
