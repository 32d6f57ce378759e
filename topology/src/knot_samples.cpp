#include "lapknot/topology/knot_samples.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include <Eigen/Geometry>

namespace lapknot::topology {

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

namespace {

// Does segment [a, b] pass through triangle (p, q, r)? Moller-Trumbore with the segment as a ray.
bool segment_hits_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& p,
                           const Eigen::Vector3d& q, const Eigen::Vector3d& r) {
  const Eigen::Vector3d direction = b - a;
  const Eigen::Vector3d e1 = q - p;
  const Eigen::Vector3d e2 = r - p;
  const Eigen::Vector3d h = direction.cross(e2);
  const double det = e1.dot(h);
  const double scale = e1.norm() * e2.norm() * direction.norm();
  if (std::abs(det) <= 1e-12 * scale) return false;  // parallel to the plane: cannot pierce it
  const Eigen::Vector3d s = a - p;
  const double u = s.dot(h) / det;
  const Eigen::Vector3d k = s.cross(e1);
  const double v = direction.dot(k) / det;
  const double t = e2.dot(k) / det;
  // A small safety band: a segment grazing the triangle's edge counts as a hit.
  const double band = 1e-6;
  return u >= -band && v >= -band && u + v <= 1 + band && t >= -band && t <= 1 + band;
}

}  // namespace

std::vector<Eigen::Vector3d> coarsened(std::vector<Eigen::Vector3d> curve, int count) {
  while (static_cast<int>(curve.size()) > std::max(count, 4)) {
    const std::size_t n = curve.size();
    std::vector<std::pair<double, std::size_t>> by_area;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d& prev = curve[(i + n - 1) % n];
      const Eigen::Vector3d& next = curve[(i + 1) % n];
      by_area.emplace_back((curve[i] - prev).cross(next - prev).norm(), i);
    }
    std::sort(by_area.begin(), by_area.end());
    bool removed = false;
    for (const auto& [area, i] : by_area) {
      const Eigen::Vector3d& prev = curve[(i + n - 1) % n];
      const Eigen::Vector3d& next = curve[(i + 1) % n];
      bool safe = true;
      // Every edge that shares no vertex with the corner (i-1, i, i+1): one that does meets the
      // triangle only at that vertex (unless it lies in its plane, which the band catches).
      const std::size_t before = (i + n - 1) % n;
      const std::size_t after = (i + 1) % n;
      for (std::size_t k = 0; k < n && safe; ++k) {
        const std::size_t k1 = (k + 1) % n;
        if (k == before || k == i || k == after || k1 == before || k1 == i || k1 == after) continue;
        safe = !segment_hits_triangle(curve[k], curve[k1], prev, curve[i], next);
      }
      if (safe) {
        curve.erase(curve.begin() + static_cast<long>(i));
        removed = true;
        break;
      }
    }
    if (!removed) break;
  }
  return curve;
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
    std::vector<Eigen::Vector3d> body = resampled(knot, std::max(layout.nodes_per_knot, 48), true);
    body = coarsened(std::move(body), layout.nodes_per_knot);
    Eigen::Vector3d low = body.front(), high = body.front();
    for (const auto& p : body) {
      low = low.cwiseMin(p);
      high = high.cwiseMax(p);
    }
    const double scale = 1.0 / (high.y() - low.y());
    for (auto& p : body) p = (p - Eigen::Vector3d(low.x(), high.y(), 0.0)) * scale + Eigen::Vector3d(x_offset, 0.0, 0.0);
    const double width = (high.x() - low.x()) * scale;
    // Cut just beside the highest node: nothing lies above it, so the tails can rise from there.
    // (Dropping the node itself would cut a corner through a coarse body.)
    const auto top = static_cast<std::size_t>(
        std::max_element(body.begin(), body.end(), [](const auto& a, const auto& b) { return a.y() < b.y(); }) - body.begin());
    const Eigen::Vector3d& peak = body[top];
    const double cut = 0.05;
    std::vector<Eigen::Vector3d> arc{peak + cut * (body[(top + 1) % body.size()] - peak)};
    for (std::size_t k = 1; k < body.size(); ++k) arc.push_back(body[(top + k) % body.size()]);
    arc.push_back(peak + cut * (body[(top + body.size() - 1) % body.size()] - peak));
    if (arc.front().x() > arc.back().x()) std::reverse(arc.begin(), arc.end());
    if (route.empty()) route.push_back({Eigen::Vector3d(x_offset - layout.tail_length * width, lane, arc.front().z()), false});
    route.push_back({Eigen::Vector3d(arc.front().x(), lane, arc.front().z()), false});
    for (const auto& p : arc) route.push_back({p, true});
    route.push_back({Eigen::Vector3d(arc.back().x(), lane, arc.back().z()), false});
    if (&knot == &knots.back()) {
      route.push_back({Eigen::Vector3d(x_offset + width + layout.tail_length * width, lane, arc.back().z()), false});
    }
    x_offset += 2.0 * width;  // the next knot starts one knot width further on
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

namespace {

// The braid's strands traced as one curve from angle `from` on the outermost strand round to
// `from` + strands * 2 pi - (from - to): the closed curve when to == from, else an open one with
// the arc between `to` and `from` of sector 0 left out.
std::vector<Eigen::Vector3d> trace_braid(const std::vector<int>& word, int strands, const BraidLayout& layout, double from,
                                         double to) {
  if (strands < 1) throw std::invalid_argument("braid: at least one strand");
  for (int g : word) {
    if (g == 0 || std::abs(g) >= strands) throw std::invalid_argument("braid: generator out of range");
  }
  const int sectors = static_cast<int>(word.size()) + 1;  // sector 0 is free of crossings
  const double sector_angle = 2.0 * std::numbers::pi / sectors;
  auto radius = [&](double position) { return layout.inner_radius + position * layout.spacing; };
  auto at = [](double angle, double r, double z) { return Eigen::Vector3d(r * std::cos(angle), r * std::sin(angle), z); };
  const int fine = 24;  // samples per sector
  std::vector<Eigen::Vector3d> out;
  auto arc = [&](double a0, double a1, double r, bool last) {
    const int samples = std::max(2, static_cast<int>(std::ceil(fine * (a1 - a0) / sector_angle)));
    for (int k = 0; k < samples + (last ? 1 : 0); ++k) out.push_back(at(a0 + (a1 - a0) * k / samples, r, 0.0));
  };
  const int start = strands - 1;  // the outermost strand: the cut lies on the hull
  int position = start;
  arc(from, 0.5 * sector_angle, radius(position), false);
  for (int turn = 0; turn < strands; ++turn) {
    for (int sector = 1; sector < sectors; ++sector) {
      const double a0 = (sector - 0.5) * sector_angle + turn * 2.0 * std::numbers::pi;
      const int g = word[static_cast<std::size_t>(sector - 1)];
      const int low = std::abs(g) - 1;  // positions low and low + 1 swap
      if (position != low && position != low + 1) {
        arc(a0, a0 + sector_angle, radius(position), false);
        continue;
      }
      const int next = position == low ? low + 1 : low;
      const double over = ((next > position) == (g > 0)) ? layout.height : -layout.height;
      if (layout.sharp) {
        // Straight across on a short diagonal, over or under the other strand at its middle: corners
        // of about 70 degrees at the link scale, as a diagram drawn by hand has.
        const double mid = a0 + 0.5 * sector_angle, w = 0.04 * sector_angle;
        arc(a0, mid - w, radius(position), true);
        out.push_back(at(mid, radius(0.5 * (position + next)), over));
        arc(mid + w, a0 + sector_angle, radius(next), false);
      } else {
        for (int k = 0; k < fine; ++k) {
          const double u = static_cast<double>(k) / fine;
          const double blend = 0.5 * (1.0 - std::cos(std::numbers::pi * u));
          out.push_back(at(a0 + u * sector_angle, radius(position + blend * (next - position)), over * std::sin(std::numbers::pi * u)));
        }
      }
      position = next;
    }
    const double a0 = turn * 2.0 * std::numbers::pi + 2.0 * std::numbers::pi - 0.5 * sector_angle;
    const bool closing = position == start;
    if (closing && turn + 1 != strands) break;
    if (turn + 1 == strands) {
      if (!closing) break;
      arc(a0, a0 + 0.5 * sector_angle + to, radius(position), to != from);
      if (to == from) out.pop_back();  // the closed curve does not repeat its first point
      return out;
    }
    arc(a0, a0 + sector_angle, radius(position), false);
  }
  throw std::invalid_argument("braid: the closure has several components (not a knot)");
}

}  // namespace

std::vector<Eigen::Vector3d> braid_closure(const std::vector<int>& word, int strands, const BraidLayout& layout) {
  return trace_braid(word, strands, layout, 0.0, 0.0);
}

std::vector<Eigen::Vector3d> braid_long_knot(const std::vector<int>& word, int strands, const BraidLayout& layout,
                                             double tail_length) {
  const double sector_angle = 2.0 * std::numbers::pi / (static_cast<double>(word.size()) + 1);
  const double half_gap = 0.3 * sector_angle;
  const std::vector<Eigen::Vector3d> body = trace_braid(word, strands, layout, half_gap, -half_gap);
  // Each end goes on along its tangent; the two tails cross once, just outside the cut (one
  // above, one below: a curl that closing at infinity removes), and point apart.
  const Eigen::Vector3d first = body.front(), last = body.back();
  const Eigen::Vector3d into_first = (body[1] - body[0]).normalized();
  const Eigen::Vector3d out_of_last = (body[body.size() - 1] - body[body.size() - 2]).normalized();
  const double crossing = (first - last).norm();  // about where the tails cross, from each end
  const int tail_samples = std::max(8, static_cast<int>(tail_length / (0.1 * crossing)));
  auto lift = [&](double d) { return layout.height * std::min(1.0, d / crossing); };
  std::vector<Eigen::Vector3d> out;
  for (int k = tail_samples; k > 0; --k) {
    const double d = tail_length * k / tail_samples;
    out.push_back(first - into_first * d + Eigen::Vector3d(0, 0, lift(d)));
  }
  out.insert(out.end(), body.begin(), body.end());
  for (int k = 1; k <= tail_samples; ++k) {
    const double d = tail_length * k / tail_samples;
    out.push_back(last + out_of_last * d - Eigen::Vector3d(0, 0, lift(d)));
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

}  // namespace lapknot::topology
