#pragma once
// Continuous collision of two thread links over one sub-step (issue 30). Every node moves on a
// straight line from its start to its end position, so the orientation of the tetrahedron
// (a0, a1, b0, b1), V(f) = link_orientation(...) below, is a cubic in the fraction f of the
// sub-step. The two links can only pass through each other at a root of V (the four points are
// coplanar), and they do so when the segments actually meet there. A root where they do not meet
// is the two lines passing each other beyond the links' ends: the side changes legitimately. So
// the side a link must be kept on is not the side it had at the start of the sub-step (a start-
// of-step sign is wrong after such a legitimate change), but the side it had just before the
// first moment the segments met, if they did.
#include <array>

#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

struct LinkMotion {
  std::array<Vec3, 4> start;  // a0, a1, b0, b1 at f = 0
  std::array<Vec3, 4> end;    // at f = 1
};

struct LinkCrossing {
  bool crossed = false;   // the segments met at some f in [0, 1]
  double fraction = 0;    // the first such f
  double side_before = 0; // sign of V just before it (+1 / -1; 0 when V vanished there too)
};

// meet_distance: how close (m) the segments must come at a moment of coplanarity to count as
// meeting. Exact roots of V (bracketed between its turning points, then bisected on V itself); a
// pair whose four points stay coplanar throughout (V identically zero, a flat thread) is checked
// by the distance of the segments at 33 moments instead.
LinkCrossing first_crossing(const LinkMotion& motion, double meet_distance);

// Orientation of the two links: (a1 - a0) x (b1 - b0) . (b0 - a0), six times the signed volume of
// the tetrahedron (a0, a1, b0, b1); positive when link b lies on the side of link a that
// (a1 - a0) x (b1 - b0) points to. It changes sign exactly when the two lines pass each other.
inline double link_orientation(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  return (a1 - a0).cross(b1 - b0).dot(b0 - a0);
}

}  // namespace lapknot::physics
