#include "lapknot/assess/knot_samples.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

namespace lapknot::assess {

std::vector<Eigen::Vector3d> torus_knot(int p, int q, int node_count) {
  std::vector<Eigen::Vector3d> out;
  const double major = 2.0;
  const double minor = 1.0;
  for (int k = 0; k < node_count; ++k) {
    const double phi = 2.0 * std::numbers::pi * k / node_count;
    const double r = major + minor * std::cos(q * phi);
    out.emplace_back(r * std::cos(p * phi), r * std::sin(p * phi), -minor * std::sin(q * phi));
  }
  return out;
}

std::vector<Eigen::Vector3d> opened_at_hull(const std::vector<Eigen::Vector3d>& closed_curve) {
  const auto extreme = static_cast<std::size_t>(
      std::max_element(closed_curve.begin(), closed_curve.end(), [](const auto& a, const auto& b) { return a.x() < b.x(); }) -
      closed_curve.begin());
  std::vector<Eigen::Vector3d> out;
  for (std::size_t k = 1; k <= closed_curve.size(); ++k) out.push_back(closed_curve[(extreme + k) % closed_curve.size()]);
  return out;
}

std::vector<Eigen::Vector3d> mirror_image(std::vector<Eigen::Vector3d> points) {
  for (auto& p : points) p.z() = -p.z();
  return points;
}

std::vector<Eigen::Vector3d> resampled(const std::vector<Eigen::Vector3d>& points, int count, bool closed) {
  std::vector<Eigen::Vector3d> path = points;
  if (closed) path.push_back(points.front());
  std::vector<double> along(path.size(), 0.0);
  for (std::size_t i = 1; i < path.size(); ++i) along[i] = along[i - 1] + (path[i] - path[i - 1]).norm();
  const double total = along.back();
  std::vector<Eigen::Vector3d> out;
  const int divisions = closed ? count : count - 1;
  std::size_t segment = 0;
  for (int k = 0; k < count; ++k) {
    const double s = total * k / divisions;
    while (segment + 2 < path.size() && along[segment + 1] < s) ++segment;
    const double length = along[segment + 1] - along[segment];
    const double f = length > 0 ? std::clamp((s - along[segment]) / length, 0.0, 1.0) : 0.0;
    out.push_back(path[segment] + f * (path[segment + 1] - path[segment]));
  }
  return out;
}

std::vector<Eigen::Vector3d> tied_along_line(const std::vector<std::vector<Eigen::Vector3d>>& knots,
                                             const LineLayout& layout) {
  // Waypoints with a flag: body points are kept as they are, tail segments get the spare nodes.
  struct Waypoint {
    Eigen::Vector3d p;
    bool body;
  };
  std::vector<Waypoint> route;
  const double lane = 0.6;  // height of the connecting tails above every body's top
  double x_offset = 0.0;
  for (const auto& knot : knots) {
    std::vector<Eigen::Vector3d> body = resampled(knot, layout.nodes_per_knot, true);
    Eigen::Vector3d low = body.front(), high = body.front();
    for (const auto& p : body) {
      low = low.cwiseMin(p);
      high = high.cwiseMax(p);
    }
    const double scale = 1.0 / (high.y() - low.y());
    for (auto& p : body) p = (p - Eigen::Vector3d(low.x(), high.y(), 0.0)) * scale + Eigen::Vector3d(x_offset, 0.0, 0.0);
    const double width = (high.x() - low.x()) * scale;
    // Cut at the highest node: the arc runs from the node after it to the node before it.
    const auto top = static_cast<std::size_t>(
        std::max_element(body.begin(), body.end(), [](const auto& a, const auto& b) { return a.y() < b.y(); }) - body.begin());
    std::vector<Eigen::Vector3d> arc;
    for (std::size_t k = 1; k < body.size(); ++k) arc.push_back(body[(top + k) % body.size()]);
    if (arc.front().x() > arc.back().x()) std::reverse(arc.begin(), arc.end());
    if (route.empty()) route.push_back({Eigen::Vector3d(x_offset - layout.tail_length * width, lane, arc.front().z()), false});
    route.push_back({Eigen::Vector3d(arc.front().x(), lane, arc.front().z()), false});
    for (const auto& p : arc) route.push_back({p, true});
    route.push_back({Eigen::Vector3d(arc.back().x(), lane, arc.back().z()), false});
    x_offset += 2.0 * width;
    if (&knot == &knots.back()) {
      route.push_back({Eigen::Vector3d(x_offset - 2.0 * width + width + layout.tail_length * width, lane, arc.back().z()), false});
    }
  }
  // Spread the spare nodes over the tail segments in proportion to their length.
  double tail_total = 0.0;
  for (std::size_t i = 1; i < route.size(); ++i) {
    if (!(route[i - 1].body && route[i].body)) tail_total += (route[i].p - route[i - 1].p).norm();
  }
  const int spare = std::max(0, layout.node_count - static_cast<int>(route.size()));
  std::vector<Eigen::Vector3d> out;
  int placed = 0;
  double tail_seen = 0.0;
  for (std::size_t i = 0; i < route.size(); ++i) {
    if (i > 0 && !(route[i - 1].body && route[i].body)) {
      const double length = (route[i].p - route[i - 1].p).norm();
      tail_seen += length;
      const int target = static_cast<int>(std::lround(spare * tail_seen / tail_total));
      const int inserts = target - placed;
      for (int k = 1; k <= inserts; ++k) {
        out.push_back(route[i - 1].p + (route[i].p - route[i - 1].p) * (static_cast<double>(k) / (inserts + 1)));
      }
      placed = target;
    }
    out.push_back(route[i].p);
  }
  return out;
}

std::vector<Eigen::Vector3d> tangled_unknot(int node_count, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi);
  std::vector<Eigen::Vector3d> out;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  for (int k = 0; k < node_count; ++k) {
    const double height = static_cast<double>(k) / (node_count - 1) - 0.5;
    if (k == node_count - 1) position.setZero();
    out.emplace_back(position.x(), position.y(), 0.6 * height);
    // A step of 0.35 in a random direction, reflected back into the unit disc.
    const double a = angle(random);
    position += 0.35 * Eigen::Vector2d(std::cos(a), std::sin(a));
    if (position.norm() > 1.0) position *= 1.0 / position.norm() - (position.norm() - 1.0);
  }
  return out;
}

}  // namespace lapknot::assess
