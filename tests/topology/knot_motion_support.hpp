#pragma once
// Moving threads for the crossing tracker's tests and benchmark: sequences of states built from
// the knot generator of knot_samples (tied_along_line), at a suture's scale (0.3 m), each step a
// small motion so that the tracker sees what it would see between physics steps.
#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "lapknot/topology/knot_samples.hpp"
#include "lapknot/topology/knot_strands.hpp"

namespace lapknot::topology::testing {

using Thread = std::vector<Eigen::Vector3d>;

inline Thread right_trefoil() { return torus_knot(2, 3, 60); }
inline Thread left_trefoil() { return mirror_image(right_trefoil()); }
inline Thread right_double_throw() { return mirror_image(strand_polyline(rational_knot_word({3, 2}), 5)); }

// The throws tied one after another along a 120-node thread scaled to 0.3 m.
inline Thread suture(const std::vector<Thread>& throws, int nodes_per_throw = 20, int node_count = 120) {
  Thread points = tied_along_line(throws, LineLayout{node_count, nodes_per_throw, 3.0});
  double length = 0;
  for (std::size_t i = 1; i < points.size(); ++i) length += (points[i] - points[i - 1]).norm();
  for (auto& p : points) p *= 0.3 / length;
  return points;
}

// The straight thread between the same two ends.
inline Thread straightened(const Thread& thread) {
  Thread line(thread.size());
  for (std::size_t i = 0; i < thread.size(); ++i) {
    const double f = static_cast<double>(i) / static_cast<double>(thread.size() - 1);
    line[i] = (1 - f) * thread.front() + f * thread.back() + Eigen::Vector3d(0, 0, 1e-3 * std::sin(7.0 * f));
  }
  return line;
}

// `steps` states turning `thread` rigidly about `axis` through its centroid by `angle` in all:
// the picture passes through every kind of Reidemeister move while the knot stays.
inline std::vector<Thread> turning(const Thread& thread, const Eigen::Vector3d& axis, double angle, int steps) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : thread) centre += p;
  centre /= static_cast<double>(thread.size());
  std::vector<Thread> states;
  for (int k = 0; k <= steps; ++k) {
    const Eigen::Matrix3d turn = Eigen::AngleAxisd(angle * k / steps, axis.normalized()).toRotationMatrix();
    Thread s = thread;
    for (auto& p : s) p = centre + turn * (p - centre);
    states.push_back(std::move(s));
  }
  return states;
}

// `steps` states morphing `from` into `to` node by node (straight-line motion of every node): the
// thread passes through itself on the way, so the knot changes.
inline std::vector<Thread> morphing(const Thread& from, const Thread& to, int steps) {
  std::vector<Thread> states;
  for (int k = 0; k <= steps; ++k) {
    const double f = static_cast<double>(k) / steps;
    Thread s(from.size());
    for (std::size_t i = 0; i < from.size(); ++i) s[i] = (1 - f) * from[i] + f * to[i];
    states.push_back(std::move(s));
  }
  return states;
}

}  // namespace lapknot::topology::testing
