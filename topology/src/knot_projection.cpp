// Closing and projecting a thread.
//
// Closure at infinity: a chord between the ends may pass through the knot, so each end is led
// radially away from the centroid to a sphere of three bounding radii, then outward within the
// picture plane to a circle of four radii, and the circle joins the two ends. Every piece after the
// radial ray lies outside the ball holding the thread, and any two such closures are isotopic, so
// the knot type does not depend on the projection direction used to build it.
//
// Crossings: a sort-and-sweep over the x-extents of the projected segments gives the candidate
// pairs (never all pairs), the caller's contact pairs are added, and each pair gets an exact test
// with orientation predicates. A node's side of another segment's line is computed from the same
// arguments for both links that share the node, so a crossing through a node is counted exactly
// once; near-degenerate directions are still avoided by the caller through `margin`.
#include "lapknot/topology/knot_projection.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>

#include <Eigen/Geometry>

namespace lapknot::topology {

namespace {

constexpr int kClosureArcSegments = 12;

}  // namespace

Eigen::Matrix3d projection_frame(const Eigen::Vector3d& direction) {
  const Eigen::Vector3d w = direction.normalized();
  const Eigen::Vector3d helper = std::abs(w.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = w.cross(helper).normalized();
  const Eigen::Vector3d v = w.cross(u);
  Eigen::Matrix3d rows;
  rows.row(0) = u.transpose();
  rows.row(1) = v.transpose();
  rows.row(2) = w.transpose();
  return rows;
}

std::vector<Eigen::Vector3d> closed_at_infinity(std::span<const Eigen::Vector3d> points) {
  std::vector<Eigen::Vector3d> closed;
  close_at_infinity(points, closed);
  return closed;
}

ClosureEnds closure_ends(std::span<const Eigen::Vector3d> points) {
  ClosureEnds ends;
  Eigen::Vector3d& centroid = ends.centroid;
  centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  // The largest distance, as the square root of the largest square (sqrt is monotonic and
  // correctly rounded: the same number as the largest of the square roots, for one root).
  double largest_squared = 0.0;
  for (const auto& p : points) largest_squared = std::max(largest_squared, (p - centroid).squaredNorm());
  double& radius = ends.radius;
  radius = std::sqrt(largest_squared);

  // Radial direction for an end; an end at the centre falls back to its tail direction.
  auto lead_out = [&](const Eigen::Vector3d& end, const Eigen::Vector3d& neighbour) {
    Eigen::Vector3d out = end - centroid;
    if (out.norm() < 0.05 * radius) out = end - neighbour;
    const Eigen::Vector3d far_point = centroid + 3.0 * radius * out.normalized();
    Eigen::Vector2d planar = (far_point - centroid).head<2>();
    if (planar.norm() < 1e-9 * radius) planar = Eigen::Vector2d(1.0, 0.0);
    planar.normalize();
    const Eigen::Vector3d on_circle(centroid.x() + 4.0 * radius * planar.x(), centroid.y() + 4.0 * radius * planar.y(),
                                    far_point.z());
    return std::pair{far_point, on_circle};
  };
  std::tie(ends.far_last, ends.circle_last) = lead_out(points.back(), points[points.size() - 2]);
  std::tie(ends.far_first, ends.circle_first) = lead_out(points.front(), points[1]);
  return ends;
}

void close_at_infinity(std::span<const Eigen::Vector3d> points, std::vector<Eigen::Vector3d>& closed) {
  const ClosureEnds ends = closure_ends(points);
  const Eigen::Vector3d& centroid = ends.centroid;
  const double radius = ends.radius;
  const Eigen::Vector3d &far_last = ends.far_last, &circle_last = ends.circle_last;
  const Eigen::Vector3d &far_first = ends.far_first, &circle_first = ends.circle_first;

  closed.assign(points.begin(), points.end());
  closed.push_back(far_last);
  closed.push_back(circle_last);
  // Around the circle from the last end to the first, the short way, depth interpolated.
  const double angle_from = std::atan2(circle_last.y() - centroid.y(), circle_last.x() - centroid.x());
  const double angle_to = std::atan2(circle_first.y() - centroid.y(), circle_first.x() - centroid.x());
  double sweep = angle_to - angle_from;
  while (sweep > std::numbers::pi) sweep -= 2 * std::numbers::pi;
  while (sweep < -std::numbers::pi) sweep += 2 * std::numbers::pi;
  for (int k = 1; k < kClosureArcSegments; ++k) {
    const double f = static_cast<double>(k) / kClosureArcSegments;
    const double angle = angle_from + f * sweep;
    closed.emplace_back(centroid.x() + 4.0 * radius * std::cos(angle), centroid.y() + 4.0 * radius * std::sin(angle),
                        circle_last.z() + f * (circle_first.z() - circle_last.z()));
  }
  closed.push_back(circle_first);
  closed.push_back(far_first);
}

const std::vector<Eigen::Vector3d>& candidate_projection_directions() {
  // Points of a golden-angle spiral on the upper half-sphere: deterministic, well spread, and with
  // irrational coordinates so none lies in a coordinate plane.
  static const std::vector<Eigen::Vector3d> directions = [] {
    std::vector<Eigen::Vector3d> out;
    const int count = 8;
    const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
    for (int k = 0; k < count; ++k) {
      const double z = 1.0 - (k + 0.5) / count;
      const double r = std::sqrt(1.0 - z * z);
      const double phi = golden * k + 0.3;
      out.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
    }
    return out;
  }();
  return directions;
}

std::optional<SegmentCrossing> segment_crossing(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                                                const Eigen::Vector3d& q1, const Eigen::Vector3d& q2) {
  const double o1 = picture_orientation(p1, p2, q1);
  const double o2 = picture_orientation(p1, p2, q2);
  if ((o1 >= 0) == (o2 >= 0)) return std::nullopt;  // b's nodes on one side of a (most pairs)
  const double o3 = picture_orientation(q1, q2, p1);
  const double o4 = picture_orientation(q1, q2, p2);
  if ((o3 >= 0) == (o4 >= 0)) return std::nullopt;
  SegmentCrossing x;
  x.s = o3 / (o3 - o4);
  x.t = o1 / (o1 - o2);
  const double depth_a = p1.z() + x.s * (p2.z() - p1.z());
  const double depth_b = q1.z() + x.t * (q2.z() - q1.z());
  x.a_over = depth_a > depth_b;
  const Eigen::Vector2d da = (p2 - p1).head<2>();
  const Eigen::Vector2d db = (q2 - q1).head<2>();
  const Eigen::Vector2d& over_dir = x.a_over ? da : db;
  const Eigen::Vector2d& under_dir = x.a_over ? db : da;
  const double turn = over_dir.x() * under_dir.y() - over_dir.y() * under_dir.x();
  x.sign = turn > 0 ? 1 : -1;
  x.sine = std::abs(da.x() * db.y() - da.y() * db.x()) / (da.norm() * db.norm());
  return x;
}

ThreadProjection project_thread(std::span<const Eigen::Vector3d> points,
                                std::span<const std::pair<int, int>> contact_pairs,
                                const Eigen::Vector3d& direction) {
  ThreadProjection result;
  result.direction = direction.normalized();
  const Eigen::Matrix3d frame = projection_frame(direction);
  std::vector<Eigen::Vector3d> in_frame(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) in_frame[i] = frame * points[i];
  const std::vector<Eigen::Vector3d> polygon = closed_at_infinity(in_frame);
  const int segment_count = static_cast<int>(polygon.size());
  const int link_count = static_cast<int>(points.size()) - 1;
  auto start = [&](int s) -> const Eigen::Vector3d& { return polygon[static_cast<std::size_t>(s)]; };
  auto end = [&](int s) -> const Eigen::Vector3d& { return polygon[static_cast<std::size_t>((s + 1) % segment_count)]; };
  auto adjacent = [&](int a, int b) {
    const int d = std::abs(a - b);
    return d <= 1 || d == segment_count - 1;
  };

  // Broad phase: sort-and-sweep over x, overlap test in y.
  std::vector<std::pair<int, int>> pairs;
  {
    std::vector<int> order(static_cast<std::size_t>(segment_count));
    for (int s = 0; s < segment_count; ++s) order[static_cast<std::size_t>(s)] = s;
    auto min_x = [&](int s) { return std::min(start(s).x(), end(s).x()); };
    auto max_x = [&](int s) { return std::max(start(s).x(), end(s).x()); };
    std::sort(order.begin(), order.end(), [&](int a, int b) { return min_x(a) < min_x(b); });
    std::vector<int> active;
    for (int s : order) {
      const double x = min_x(s);
      std::erase_if(active, [&](int a) { return max_x(a) < x; });
      const double y0 = std::min(start(s).y(), end(s).y());
      const double y1 = std::max(start(s).y(), end(s).y());
      for (int a : active) {
        if (adjacent(a, s)) continue;
        if (std::max(start(a).y(), end(a).y()) < y0 || std::min(start(a).y(), end(a).y()) > y1) continue;
        pairs.emplace_back(std::min(a, s), std::max(a, s));
      }
      active.push_back(s);
    }
    for (const auto& [a, b] : contact_pairs) {
      if (a < 0 || b < 0 || a >= link_count || b >= link_count || adjacent(a, b)) continue;
      pairs.emplace_back(std::min(a, b), std::max(a, b));
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  }
  result.candidate_pairs = static_cast<int>(pairs.size());

  struct Event {
    double parameter;  // segment index + fraction along it
    int crossing;
    bool over;
  };
  std::vector<Event> events;
  double margin = 1.0;
  for (const auto& [a, b] : pairs) {
    const std::optional<SegmentCrossing> x = segment_crossing(start(a), end(a), start(b), end(b));
    if (!x) continue;
    const int crossing = static_cast<int>(result.code.signs.size());
    result.code.signs.push_back(x->sign);
    events.push_back({a + x->s, crossing, x->a_over});
    events.push_back({b + x->t, crossing, !x->a_over});
    margin = std::min(margin, x->margin());
  }
  std::sort(events.begin(), events.end(), [](const Event& x, const Event& y) { return x.parameter < y.parameter; });
  result.code.events.reserve(events.size());
  for (const Event& e : events) result.code.events.push_back({e.crossing, e.over});
  result.margin = margin;
  return result;
}

}  // namespace lapknot::topology
