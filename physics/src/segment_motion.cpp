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

// V(f) = v0 + c1 f + c2 f^2 + c3 f^3, from its samples at 0, 1/3, 2/3, 1 (V is exactly cubic).
struct VolumeCubic {
  double v0 = 0, v1 = 0, v2 = 0, v3 = 0;  // the samples
  double c1 = 0, c2 = 0, c3 = 0;
  bool vanishes() const { return v0 == 0 && v1 == 0 && v2 == 0 && v3 == 0; }
};

VolumeCubic volume_cubic(const MovingLinks& links) {
  // The coefficients by Lagrange interpolation through the four samples.
  VolumeCubic v;
  v.v0 = links.volume(0), v.v1 = links.volume(1.0 / 3), v.v2 = links.volume(2.0 / 3), v.v3 = links.volume(1);
  v.c1 = (-11 * v.v0 + 18 * v.v1 - 9 * v.v2 + 2 * v.v3) / 2;
  v.c2 = (18 * v.v0 - 45 * v.v1 + 36 * v.v2 - 9 * v.v3) / 2;
  v.c3 = (-9 * v.v0 + 27 * v.v1 - 27 * v.v2 + 9 * v.v3) / 2;
  return v;
}

// Coplanar throughout: the segments meet only where their distance vanishes.
LinkCrossing coplanar_crossing(const MovingLinks& links, double meet_distance) {
  LinkCrossing out;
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

// The ends of the monotone pieces of V in [0, 1]: 0, the roots of V' = 3 c3 f^2 + 2 c2 f + c1
// inside (0, 1) in increasing order, 1. cuts[0..count] are the ends of `count` pieces.
struct MonotonePieces {
  std::array<double, 4> cuts{0, 1, 1, 1};
  int count = 1;
};

MonotonePieces monotone_pieces(const VolumeCubic& v) {
  MonotonePieces pieces;
  auto add_cut = [&](double f) {
    if (f > 0 && f < 1) pieces.cuts[static_cast<std::size_t>(pieces.count++)] = f;
  };
  const double qa = 3 * v.c3, qb = 2 * v.c2, qc = v.c1;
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
  if (pieces.count == 3 && pieces.cuts[2] < pieces.cuts[1]) std::swap(pieces.cuts[1], pieces.cuts[2]);
  pieces.cuts[static_cast<std::size_t>(pieces.count)] = 1;
  return pieces;
}

// The root of V on the monotone piece [lo, hi], bisected on V itself; false when V keeps its sign
// there. A root at hi counts only on the last piece (elsewhere it is the next piece's lo).
bool root_on_piece(const MovingLinks& links, double lo, double hi, bool last_piece, double& root) {
  double vlo = links.volume(lo);
  const double vhi = links.volume(hi);
  if (vlo == 0) {
    root = lo;
  } else if (vhi == 0 && last_piece) {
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
    return false;
  }
  return true;
}

}  // namespace

LinkCrossing first_crossing(const LinkMotion& motion, double meet_distance) {
  const MovingLinks links{motion};
  const VolumeCubic v = volume_cubic(links);
  if (v.vanishes()) return coplanar_crossing(links, meet_distance);
  // The first root of V, piece by piece, where the segments actually meet.
  const MonotonePieces pieces = monotone_pieces(v);
  LinkCrossing out;
  double previous_root = 0;
  for (int piece = 0; piece < pieces.count; ++piece) {
    double root;
    const double lo = pieces.cuts[static_cast<std::size_t>(piece)], hi = pieces.cuts[static_cast<std::size_t>(piece) + 1];
    if (!root_on_piece(links, lo, hi, piece + 1 == pieces.count, root)) continue;
    if (links.distance(root) <= meet_distance) {
      out.crossed = true;
      out.fraction = root;
      out.side_before = sign_of(links.volume(0.5 * (previous_root + root)));
      if (out.side_before == 0) out.side_before = sign_of(v.v0);
      return out;
    }
    previous_root = root;
  }
  return out;
}

}  // namespace lapknot::physics
