#pragma once
// Helpers shared by the knot tests: rigid motions, bounded noise that provably keeps the knot type,
// and brute-force contact pairs (test code may afford O(n^2)).
#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "lapknot/topology/knot_classify.hpp"

namespace lapknot::topology::testing {

inline Eigen::Matrix3d random_rotation(std::uint32_t seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal;
  Eigen::Quaterniond q(normal(random), normal(random), normal(random), normal(random));
  return q.normalized().toRotationMatrix();
}

inline std::vector<Eigen::Vector3d> transformed(std::vector<Eigen::Vector3d> points, const Eigen::Matrix3d& rotation,
                                                double scale = 1.0, const Eigen::Vector3d& shift = Eigen::Vector3d::Zero()) {
  for (auto& p : points) p = scale * (rotation * p) + shift;
  return points;
}

// Distance between segments [a0, a1] and [b0, b1] (clamped closest points).
inline double segment_distance(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1, const Eigen::Vector3d& b0,
                               const Eigen::Vector3d& b1) {
  const Eigen::Vector3d d1 = a1 - a0, d2 = b1 - b0, r = a0 - b0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  const double c = d1.dot(r), b = d1.dot(d2);
  const double denom = a * e - b * b;
  double s = denom > 1e-300 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  double t = (b * s + f) / e;
  if (t < 0.0) {
    t = 0.0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1.0) {
    t = 1.0;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  return ((a0 + s * d1) - (b0 + t * d2)).norm();
}

// Smallest distance between two links of an open polyline that share no node.
inline double min_separation(const std::vector<Eigen::Vector3d>& p) {
  double best = 1e300;
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    for (std::size_t j = i + 2; j + 1 < p.size(); ++j) best = std::min(best, segment_distance(p[i], p[i + 1], p[j], p[j + 1]));
  }
  return best;
}

// Moves every node by at most a quarter of the smallest separation: no link can pass through
// another during the straight-line motion, so the knot type is unchanged.
inline std::vector<Eigen::Vector3d> with_noise(std::vector<Eigen::Vector3d> points, std::uint32_t seed) {
  const double bound = 0.25 * min_separation(points) / std::sqrt(3.0);
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(-bound, bound);
  for (auto& p : points) p += Eigen::Vector3d(uniform(random), uniform(random), uniform(random));
  return points;
}

// Link pairs closer than `distance`, as a physics self-collision would report them.
inline std::vector<std::pair<int, int>> contacts_within(const std::vector<Eigen::Vector3d>& p, double distance) {
  std::vector<std::pair<int, int>> out;
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    for (std::size_t j = i + 2; j + 1 < p.size(); ++j) {
      if (segment_distance(p[i], p[i + 1], p[j], p[j + 1]) < distance) out.emplace_back(static_cast<int>(i), static_cast<int>(j));
    }
  }
  return out;
}

inline std::vector<std::string> factor_names(const KnotReport& report) {
  std::vector<std::string> names;
  for (const auto& f : report.factors) names.push_back(f.name);
  return names;
}

}  // namespace lapknot::topology::testing
