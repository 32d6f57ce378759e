#pragma once
// Knots written as words in crossings of vertical strands: braid closures and 4-plats (rational
// knots from their Conway notation). Letter +k crosses the strands at positions k-1 and k with the
// strand that starts lower-left passing over; -k lets the lower-right one pass over. One
// description gives both a Gauss code (exact, for the knot table) and a 3-D polyline (for tests,
// samples and benchmarks), so the projection pipeline can be checked against the exact diagram.
#include <vector>

#include <Eigen/Core>

#include "lapknot/topology/knot_diagram.hpp"

namespace lapknot::topology {

enum class StrandClosure {
  braid,  // the top of each position joins the bottom of the same position, around the side
  plat,   // caps join positions (0,1), (2,3), ... at the top and at the bottom
};

struct StrandWord {
  int strands = 2;
  std::vector<int> letters;  // +-k for k in 1..strands-1
  StrandClosure closure = StrandClosure::braid;
};

// The rational knot with Conway notation [a1 a2 ... an] (e.g. {3, 2} is 5_2) as a 4-plat.
StrandWord rational_knot_word(const std::vector<int>& conway);
// The same word with every crossing switched: the mirror image.
StrandWord mirrored(StrandWord word);

// Traces the closed curve. Throws std::invalid_argument when the closure has more than one
// component (a link, not a knot) or a letter is out of range.
GaussCode gauss_code(const StrandWord& word);

// The closed curve in 3-D (z toward the viewer lifts over-strands), `samples_per_letter` points
// through each crossing. Consecutive duplicates are never produced; the last point is not repeated.
std::vector<Eigen::Vector3d> strand_polyline(const StrandWord& word, int samples_per_letter = 4);

}  // namespace lapknot::topology
