#pragma once
// Synthetic threads with a known knot type, for tests, benchmarks and demos: parametric torus
// knots, closed curves cut open with tails led apart, several knots tied one after another along a
// line (their connected sum), unknots with many crossings, and resampling to a node count.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace lapknot::topology {

// The (p, q) torus knot, p turns around the axis and q through the hole; (2, 3) is the
// right-handed trefoil (positive crossings) and mirroring z gives the left one.
std::vector<Eigen::Vector3d> torus_knot(int p, int q, int node_count);

// A closed curve as an open thread that starts just after its vertex of largest x and ends on
// it: the ends sit on the outer boundary, so closing at infinity restores the same knot.
std::vector<Eigen::Vector3d> opened_at_hull(const std::vector<Eigen::Vector3d>& closed_curve);

// Mirror image (z -> -z).
std::vector<Eigen::Vector3d> mirror_image(std::vector<Eigen::Vector3d> points);

// `count` points evenly spaced by arc length along a closed (`closed` = true) or open polyline.
std::vector<Eigen::Vector3d> resampled(const std::vector<Eigen::Vector3d>& points, int count, bool closed);

// Removes vertices of a closed polygon, smallest corner first, but only where the triangle cut
// off is pierced by no other edge: each removal is an isotopy, so the knot type is kept. Stops at
// `count` vertices or when no vertex can be removed safely.
std::vector<Eigen::Vector3d> coarsened(std::vector<Eigen::Vector3d> closed_curve, int count);

struct LineLayout {
  int node_count = 120;          // nodes of the whole thread
  int nodes_per_knot = 40;       // nodes of each knot's body: resampled, then coarsened safely below 48
  double tail_length = 3.0;      // beyond the first and last knot, in knot widths
};

// Ties each closed curve, in order, into one thread running along +x: every curve is scaled to
// unit height, cut open at its highest point and joined to the next at a height above all of them,
// so the thread closed at infinity is the connected sum of the curves. The tails point apart (-x
// and +x), as in a knot pulled tight between two hands.
std::vector<Eigen::Vector3d> tied_along_line(const std::vector<std::vector<Eigen::Vector3d>>& knots,
                                             const LineLayout& layout = {});

// The closure of a braid on `strands` strands, laid flat as a compact closed-braid diagram: strand
// position p runs round the centre at radius inner_radius + p * spacing, and a generator +i / -i
// (1-based) swaps positions i-1 and i, the strand moving outwards passing over (+i) or under (-i)
// the other by `height`. One crossing-free sector at angle 0 holds the outermost point, where
// braid_long_knot cuts the curve. Smooth: each swap is a half-cosine in radius and a half-sine
// in height, sampled finely. Sharp: the swap is one short straight diagonal with a corner of about
// 70 degrees at each end and one at its middle (over or under), the corners of a diagram drawn by
// hand. Every word whose closure is one component
// gives one closed curve; a link (several components) is refused with std::invalid_argument.
// Trefoil: {1, 1, 1} on 2 strands; figure-eight: {1, -2, 1, -2}; 5_2: {1, 1, 1, 2, -1, 2}; connected
// sums append a word shifted onto the next strands (square: {1, 1, 1, -2, -2, -2}).
struct BraidLayout {
  double inner_radius = 5.0;
  double spacing = 2.5;
  double height = 1.5;
  bool sharp = false;
};
std::vector<Eigen::Vector3d> braid_closure(const std::vector<int>& word, int strands, const BraidLayout& layout = {});

// The same braid as an open thread, pulled-knot style: the closure cut in its crossing-free
// sector (on the hull), each end led on straight along its tangent for tail_length. The tails
// cross once just outside the cut, one above the other (a curl that closing the thread at
// infinity removes), so the thread is the braid closure's knot.
std::vector<Eigen::Vector3d> braid_long_knot(const std::vector<int>& word, int strands, const BraidLayout& layout,
                                             double tail_length);

// An unknotted open thread whose projections cross themselves many times: a random walk in a
// disc whose height rises monotonically from the first node (at the disc centre, lowest) to the
// last (at the centre, highest). Deterministic for a seed.
std::vector<Eigen::Vector3d> tangled_unknot(int node_count, std::uint32_t seed);

}  // namespace lapknot::topology
