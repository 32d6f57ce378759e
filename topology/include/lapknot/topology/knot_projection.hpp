#pragma once
// From a thread (an open polyline) to a signed Gauss code: close it at infinity, project it along
// a direction, find the crossings. See knot_projection.cpp for the design.
#include <algorithm>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lapknot/topology/knot_diagram.hpp"

namespace lapknot::topology {

struct ThreadProjection {
  GaussCode code;                               // every crossing of the closed curve, unsimplified
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  // unit, toward the viewer
  // Smallest clearance of a crossing from the ends of its two links (as a fraction of each link)
  // or sine of the crossing angle, whichever is smaller: near 0 means the direction is close to
  // degenerate (a crossing through a node, or two links seen almost parallel).
  double margin = 0.0;
  int candidate_pairs = 0;  // link pairs handed to the exact crossing test (broad phase output)
};

// The closed curve as a polygon in the projection frame (x, y in the picture plane, z toward the
// viewer): the thread, then each end led radially out of the bounding sphere, then outward in the
// picture plane and around a circle that encloses everything. Exposed for tests.
std::vector<Eigen::Vector3d> closed_at_infinity(std::span<const Eigen::Vector3d> points_in_view_frame);
// The same into a buffer the caller keeps (no allocation once its capacity suffices): the
// thread's n points, then 15 more; segment s joins closed[s] and closed[(s + 1) % size]: n - 1 is
// the last end's radial ray, n its lead in the picture plane, n + 1 .. n + 12 the circle, n + 13
// the first end's lead and n + 14 its ray back to the first point.
void close_at_infinity(std::span<const Eigen::Vector3d> points_in_view_frame, std::vector<Eigen::Vector3d>& closed);

// The closure's corners: each end's far point (3 radii out along its ray) and its point on the
// circle (4 radii, in the picture plane), with the centroid and radius they are built from.
// close_at_infinity joins them; the crossing tracker needs only these (the circle crosses nothing).
struct ClosureEnds {
  Eigen::Vector3d far_last, circle_last, circle_first, far_first;
  Eigen::Vector3d centroid;
  double radius = 0;
};
ClosureEnds closure_ends(std::span<const Eigen::Vector3d> points_in_view_frame);

// Rows u, v, w of the view frame for `direction` (need not be unit): w toward the viewer, u and v
// the picture plane. project_thread works in this frame; so does the crossing tracker.
Eigen::Matrix3d projection_frame(const Eigen::Vector3d& direction);

// Twice the signed area of triangle (a, b, c) in the picture (x, y): positive when c lies to the
// left of the line from a to b. Every side test of the crossing code is this one expression.
inline double picture_orientation(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Where segment a = [p1, p2] crosses segment b = [q1, q2] in the picture (x, y of the view frame),
// nullopt when they do not. Orientation predicates: a node's side of a line is computed from the
// same arguments for both links that share it, so a crossing through a node is counted once.
struct SegmentCrossing {
  double s = 0, t = 0;  // fraction along a and along b
  bool a_over = false;  // a is nearer the viewer (larger z)
  int sign = 1;         // +1 when the under-strand points counter-clockwise of the over-strand
  double sine = 0;      // |sine| of the crossing angle in the picture
  // Clearance from the links' ends as a fraction of each link, or the sine, whichever is smaller.
  double margin() const { return std::min({s, 1 - s, t, 1 - t, sine}); }
};
std::optional<SegmentCrossing> segment_crossing(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                                                const Eigen::Vector3d& q1, const Eigen::Vector3d& q2);

// Projects along `direction` (need not be unit). `points` must hold at least 2 distinct, finite
// points with no two consecutive equal; contact_pairs are link index pairs (link i joins points i
// and i+1) that the caller knows touch: they are tested in addition to the broad phase's pairs.
ThreadProjection project_thread(std::span<const Eigen::Vector3d> points,
                                std::span<const std::pair<int, int>> contact_pairs,
                                const Eigen::Vector3d& direction);

// Fixed, deterministic candidate directions, spread over the half-sphere and chosen away from the
// coordinate axes and planes (a simulated thread often lies in such a plane).
const std::vector<Eigen::Vector3d>& candidate_projection_directions();

}  // namespace lapknot::topology
