#pragma once
// From a thread (an open polyline) to a signed Gauss code: close it at infinity, project it along
// a direction, find the crossings. See knot_projection.cpp for the design.
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lapknot/assess/knot_diagram.hpp"

namespace lapknot::assess {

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

// Projects along `direction` (need not be unit). `points` must hold at least 2 distinct, finite
// points with no two consecutive equal; contact_pairs are link index pairs (link i joins points i
// and i+1) that the caller knows touch: they are tested in addition to the broad phase's pairs.
ThreadProjection project_thread(std::span<const Eigen::Vector3d> points,
                                std::span<const std::pair<int, int>> contact_pairs,
                                const Eigen::Vector3d& direction);

// Fixed, deterministic candidate directions, spread over the half-sphere and chosen away from the
// coordinate axes and planes (a simulated thread often lies in such a plane).
const std::vector<Eigen::Vector3d>& candidate_projection_directions();

}  // namespace lapknot::assess
