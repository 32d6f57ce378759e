#include "lapknot/physics/thread_state.hpp"

#include <algorithm>
#include <stdexcept>

#include "lapknot/physics/forces.hpp"

namespace lapknot::physics {

namespace {
ThreadState blank(const ThreadModel& model) {
  ThreadState s;
  const auto n = static_cast<std::size_t>(model.node_count);
  s.position.assign(n, Vec3::Zero());
  s.velocity.assign(n, Vec3::Zero());
  s.torsion.assign(n, 0.0);
  s.torsion_rate.assign(n, 0.0);
  return s;
}
}  // namespace

ThreadState make_straight_state(const ThreadModel& model, const Vec3& start, const Vec3& direction) {
  if (!(direction.norm() > 0)) throw std::invalid_argument("direction: must be a non-zero vector");
  ThreadState s = blank(model);
  const Vec3 d = direction.normalized();
  s.position[0] = start;
  for (int i = 1; i < model.node_count; ++i) s.position[i] = s.position[i - 1] + d * model.link_rest_length[i - 1];
  return s;
}

ThreadState make_state_along(const ThreadModel& model, std::span<const Vec3> polyline) {
  if (polyline.size() < 2) throw std::invalid_argument("points: need at least 2 points");
  double available = 0;
  for (std::size_t k = 1; k < polyline.size(); ++k) available += (polyline[k] - polyline[k - 1]).norm();
  // Rounding in a file may leave the polyline a hair short: a thousandth of a link is forgiven.
  if (available + 1e-3 * model.link_rest_length.back() < model.total_length()) {
    throw std::invalid_argument("points: polyline is " + std::to_string(available) +
                                " m long, shorter than the thread (" + std::to_string(model.total_length()) + " m)");
  }
  ThreadState s = blank(model);
  // Walk the polyline at arc length; nodes sit at the cumulative rest lengths (so links start at
  // their rest length wherever the polyline is straight between nodes).
  std::size_t seg = 0;
  double seg_start = 0;  // arc length at polyline[seg]
  double target = 0;
  for (int i = 0; i < model.node_count; ++i) {
    if (i > 0) target += model.link_rest_length[i - 1];
    while (seg + 1 < polyline.size() - 1 && seg_start + (polyline[seg + 1] - polyline[seg]).norm() < target) {
      seg_start += (polyline[seg + 1] - polyline[seg]).norm();
      ++seg;
    }
    const Vec3 a = polyline[seg], b = polyline[seg + 1];
    const double len = (b - a).norm();
    const double f = len > 0 ? std::min(1.0, (target - seg_start) / len) : 0.0;
    s.position[i] = a + f * (b - a);
  }
  // Nodes closer than a thousandth of a link anywhere (not only neighbours) would give contact and
  // bending directions no meaning: refuse them now rather than produce a NaN later. Sorting by x
  // keeps this O(n log n).
  std::vector<int> order(static_cast<std::size_t>(model.node_count));
  for (int i = 0; i < model.node_count; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return s.position[a].x() < s.position[b].x(); });
  double shortest = model.link_rest_length[0];
  for (double l : model.link_rest_length) shortest = std::min(shortest, l);
  const double tolerance = 1e-3 * shortest;
  for (std::size_t k = 0; k < order.size(); ++k) {
    for (std::size_t j = k + 1; j < order.size(); ++j) {
      if (s.position[order[j]].x() - s.position[order[k]].x() > tolerance) break;
      if ((s.position[order[j]] - s.position[order[k]]).norm() < tolerance) {
        throw std::invalid_argument("points: nodes " + std::to_string(std::min(order[k], order[j])) + " and " +
                                    std::to_string(std::max(order[k], order[j])) +
                                    " coincide (the polyline doubles back onto itself)");
      }
    }
  }
  return s;
}

std::vector<std::pair<int, int>> ThreadState::pieces() const {
  std::vector<std::pair<int, int>> out;
  int first = 0;
  for (const int link : parted) {
    out.emplace_back(first, link);
    first = link + 1;
  }
  if (node_count() > 0) out.emplace_back(first, node_count() - 1);
  return out;
}

EnergyBreakdown compute_energy(const ThreadModel& m, const ThreadState& s) {
  EnergyBreakdown e;
  const int n = m.node_count;
  for (int i = 0; i < n; ++i) {
    e.kinetic += 0.5 * m.node_mass[i] * s.velocity[i].squaredNorm();
    if (m.terms.twist) e.kinetic += 0.5 * m.node_inertia[i] * s.torsion_rate[i] * s.torsion_rate[i];
    if (m.terms.gravity) e.gravity -= m.node_mass[i] * m.gravity.dot(s.position[i]);
  }
  for (int i = 0; i + 1 < n; ++i) {
    if (!s.intact(i)) continue;
    if (m.terms.stretch) {
      e.stretch += forces::stretch(s.position[i], s.position[i + 1], m.link_rest_length[i], m.stretch_stiffness[i]).energy;
    }
    if (m.terms.twist) {
      const double dq = s.torsion[i + 1] - s.torsion[i];
      e.twist += 0.5 * m.torsion_stiffness[i] * dq * dq;
    }
  }
  if (m.terms.bend) {
    for (int i = 1; i + 1 < n; ++i) {
      if (!s.intact(i - 1) || !s.intact(i)) continue;
      e.bend += forces::bend(s.position[i - 1], s.position[i], s.position[i + 1], m.bend_stiffness[i]).energy;
    }
  }
  return e;
}

}  // namespace lapknot::physics
