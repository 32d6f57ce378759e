#pragma once
// Small scene builders shared by the physics tests.
#include <cmath>
#include <functional>
#include <numbers>
#include <vector>

#include "lapknot/physics/simulator.hpp"

namespace lapknot::physics::testing {

inline ThreadMaterial nylon(double length, int nodes) {
  ThreadMaterial m;
  m.length = length;
  m.node_count = nodes;
  return m;
}

// 3-0 nylon at 1.25 mm links for environment scenes: no self-contact (nothing touches itself in
// them) and no torsion, optionally without gravity.
inline ThreadModel environment_nylon(int nodes, bool gravity = true) {
  ThreadMaterial m;
  m.node_count = nodes;
  m.length = 1.25e-3 * (nodes - 1);
  ThreadModel model = make_model(m);
  model.terms.self_contact = model.terms.contact_projection = false;
  model.terms.twist = model.terms.twist_coupling = false;
  model.terms.gravity = gravity;
  return model;
}

inline ControlNode pin(int node, const Vec3& at) {
  ControlNode c;
  c.node = node;
  c.position = at;
  return c;
}

// Runs `steps` steps; `update` may change the controls before each step. Returns false (and stops)
// on the first step that does not report Ok.
inline bool run(Simulator& sim, ThreadState& state, std::vector<ControlNode>& controls, double dt, int steps,
                const std::function<void(int, std::vector<ControlNode>&)>& update = {},
                const std::function<void(int)>& after = {}) {
  for (int k = 0; k < steps; ++k) {
    if (update) update(k, controls);
    if (sim.step(state, controls, dt).status != StepStatus::Ok) return false;
    if (after) after(k);
  }
  return true;
}

// An overhand knot: the trefoil (sin t + 2 sin 2t, cos t - 2 cos 2t, -sin 3t), cut open around
// t = pi/3 where its projection is outermost (radius 3), its two ends led away along the tangent
// line there. The tails stay outside the knot's projection, so the curve closed at infinity is a
// trefoil; they point apart, as when a knot is pulled. scale: metres per trefoil unit.
inline std::vector<Vec3> overhand_polyline(double scale, double tail, int samples = 600) {
  const double pi = std::numbers::pi, gap = 0.25;
  auto point = [&](double t) -> Vec3 {
    return Vec3(std::sin(t) + 2 * std::sin(2 * t), std::cos(t) - 2 * std::cos(2 * t), -std::sin(3 * t)) * scale;
  };
  auto tangent = [&](double t) -> Vec3 {
    return Vec3(std::cos(t) + 4 * std::cos(2 * t), -std::sin(t) + 4 * std::sin(2 * t), -3 * std::cos(3 * t)).normalized();
  };
  const double t_start = pi / 3 + gap, t_end = pi / 3 + 2 * pi - gap;
  std::vector<Vec3> line;
  const int tail_samples = 20;
  for (int k = tail_samples; k > 0; --k) line.push_back(point(t_start) - tangent(t_start) * (tail * k / tail_samples));
  for (int k = 0; k <= samples; ++k) line.push_back(point(t_start + (t_end - t_start) * k / samples));
  for (int k = 1; k <= tail_samples; ++k) line.push_back(point(t_end) + tangent(t_end) * (tail * k / tail_samples));
  return line;
}

// A parabolic arc of the given arc length between (-b, 0, 0) and (b, 0, 0), sagging along -z.
inline std::vector<Vec3> parabola_polyline(double half_span, double length, int samples = 400) {
  auto make = [&](double depth) {
    std::vector<Vec3> p;
    for (int k = 0; k <= samples; ++k) {
      const double x = -half_span + 2 * half_span * k / samples;
      p.push_back(Vec3(x, 0, -depth * (1 - (x / half_span) * (x / half_span))));
    }
    return p;
  };
  auto arc = [](const std::vector<Vec3>& p) {
    double l = 0;
    for (std::size_t k = 1; k < p.size(); ++k) l += (p[k] - p[k - 1]).norm();
    return l;
  };
  double lo = 0, hi = length;
  for (int k = 0; k < 100; ++k) {
    const double mid = 0.5 * (lo + hi);
    (arc(make(mid)) < length ? lo : hi) = mid;
  }
  return make(hi);
}

inline double polyline_length(const std::vector<Vec3>& p) {
  double l = 0;
  for (std::size_t k = 1; k < p.size(); ++k) l += (p[k] - p[k - 1]).norm();
  return l;
}

}  // namespace lapknot::physics::testing
