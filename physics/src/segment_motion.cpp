#include "lapknot/physics/segment_motion.hpp"

#include <algorithm>
#include <cmath>

#include "lapknot/physics/forces.hpp"

namespace lapknot::physics {

namespace {

struct MovingLinks {
  const LinkMotion& m;
  Vec3 at(int k, double f) const { return m.start[k] + f * (m.end[k] - m.start[k]); }
  double volume(double f) const { return link_orientation(at(0, f), at(1, f), at(2, f), at(3, f)); }
  double distance(double f) const { return forces::closest_points(at(0, f), at(1, f), at(2, f), at(3, f)).distance; }
};

double sign_of(double v) { return v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0; }

}  // namespace

LinkCrossing first_crossing(const LinkMotion& motion, double meet_distance) {
  const MovingLinks links{motion};
  // V is exactly cubic in f: its coefficients from four samples (Lagrange at 0, 1/3, 2/3, 1).
  const double v0 = links.volume(0), v1 = links.volume(1.0 / 3), v2 = links.volume(2.0 / 3), v3 = links.volume(1);
  const double c1 = (-11 * v0 + 18 * v1 - 9 * v2 + 2 * v3) / 2;
  const double c2 = (18 * v0 - 45 * v1 + 36 * v2 - 9 * v3) / 2;
  const double c3 = (-9 * v0 + 27 * v1 - 27 * v2 + 9 * v3) / 2;
  LinkCrossing out;
  if (v0 == 0 && v1 == 0 && v2 == 0 && v3 == 0) {
    // Coplanar throughout: the segments meet only where their distance vanishes.
    for (int k = 0; k <= 32; ++k) {
      const double f = k / 32.0;
      if (links.distance(f) <= meet_distance) {
        out.crossed = true;
        out.fraction = f;
        return out;
      }
    }
    return out;
  }
  // Monotone pieces of V between the roots of V' = 3 c3 f^2 + 2 c2 f + c1 inside (0, 1).
  std::array<double, 4> cuts{0, 1, 1, 1};
  int cut_count = 1;
  auto add_cut = [&](double f) {
    if (f > 0 && f < 1) cuts[static_cast<std::size_t>(cut_count++)] = f;
  };
  const double qa = 3 * c3, qb = 2 * c2, qc = c1;
  const double scale = std::abs(qa) + std::abs(qb) + std::abs(qc);
  if (std::abs(qa) > 1e-12 * scale) {
    const double disc = qb * qb - 4 * qa * qc;
    if (disc >= 0) {
      const double root = std::sqrt(disc);
      // The numerically stable pair of roots.
      const double q = -0.5 * (qb + (qb >= 0 ? root : -root));
      if (q != 0) {
        add_cut(q / qa);
        add_cut(qc / q);
      } else {
        add_cut(0.0);
      }
    }
  } else if (std::abs(qb) > 1e-12 * scale) {
    add_cut(-qc / qb);
  }
  if (cut_count == 3 && cuts[2] < cuts[1]) std::swap(cuts[1], cuts[2]);
  cuts[static_cast<std::size_t>(cut_count)] = 1;
  double previous_root = 0;
  for (int piece = 0; piece < cut_count; ++piece) {
    double lo = cuts[static_cast<std::size_t>(piece)], hi = cuts[static_cast<std::size_t>(piece) + 1];
    double vlo = links.volume(lo);
    const double vhi = links.volume(hi);
    double root;
    if (vlo == 0) {
      root = lo;
    } else if (vhi == 0 && piece + 1 == cut_count) {
      root = hi;
    } else if ((vlo > 0) != (vhi > 0) && vhi != 0) {
      for (int it = 0; it < 60 && hi - lo > 1e-15; ++it) {
        const double mid = 0.5 * (lo + hi), vm = links.volume(mid);
        if (vm == 0) {
          lo = hi = mid;
          break;
        }
        if ((vm > 0) == (vlo > 0)) lo = mid, vlo = vm;
        else hi = mid;
      }
      root = 0.5 * (lo + hi);
    } else {
      continue;
    }
    if (links.distance(root) <= meet_distance) {
      out.crossed = true;
      out.fraction = root;
      out.side_before = sign_of(links.volume(0.5 * (previous_root + root)));
      if (out.side_before == 0) out.side_before = sign_of(v0);
      return out;
    }
    previous_root = root;
  }
  return out;
}

}  // namespace lapknot::physics
