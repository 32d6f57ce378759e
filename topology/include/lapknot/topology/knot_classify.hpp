#pragma once
// Which knot does the thread hold? classify_knot closes the thread at infinity, projects it along
// a generic direction, simplifies the diagram, computes the Jones polynomial and factorises it over
// the prime-knot table, then names the result in surgeons' terms (domain.md section 4).
//
// Throw senses and chirality (the convention lapknot uses everywhere): a throw is "right" when
// its crossings are positive, giving the right-handed trefoil 3_1 for a single throw and the
// positive-leaning 5_2 for a double throw (an extra wrap adds a full twist of the same hand, so
// the same sense keeps the same chirality); "left" gives 3_1* and 5_2*. Square = 3_1 # 3_1*,
// surgeon = 5_2 # 3_1* (or mirror), i.e. "opposite" always means opposite table chirality.
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lapknot/topology/knot_diagram.hpp"
#include "lapknot/topology/knot_polynomial.hpp"
#include "lapknot/topology/knot_table.hpp"
#include "lapknot/common/knot_type.hpp"

namespace lapknot::topology {

struct KnotOptions {
  // Force one projection direction (tests of direction independence); otherwise the first
  // candidate direction whose margin exceeds good_margin is used, or the best one.
  std::optional<Eigen::Vector3d> projection_direction;
  double good_margin = 0.05;
  std::size_t max_boundary_states = 1u << 15;  // see JonesOptions
  int max_factors = 6;
  // A thread of more nodes is first resampled to this many, evenly along its arc, so the cost is
  // bounded (issue 28.10: 10,000 points took 18 s). Threads of the simulator (94-300 nodes) are
  // classified as they are; a finer curve keeps its knot type as long as no two strands come
  // closer than about its length / max_nodes (docs/knots.md, "Limits"). Below 2: no resampling.
  int max_nodes = 1000;
};

struct KnotFactorReport {
  std::string name;        // "3_1", "3_1*"
  std::string chirality;   // "right", "left", "achiral"
  int crossing_number = 0;
};

struct KnotReport {
  // Surgical name (common/knot_type.hpp): unknot, overhand, square, granny, double-overhand,
  // surgeon, surgeon-granny, figure-eight, fls-intracorporeal; kOther for any other knot;
  // kTooComplex when the diagram could not be reduced within the limits (nothing is then known).
  KnotType type = KnotType::kUnknot;
  bool identified = false;                 // the Jones polynomial factorised over the table
  bool ambiguous = false;                  // it factorised in more than one way
  std::vector<KnotFactorReport> factors;   // empty for the unknot
  int crossings = 0;                       // left after Reidemeister I/II simplification
  int raw_crossings = 0;                   // of the projection, before simplification
  int nodes_classified = 0;                // nodes of the curve projected (after KnotOptions::max_nodes)
  int writhe = 0;                          // of the simplified diagram
  LaurentPolynomial jones;                 // V(t); zero when too complex
  std::string jones_text;
  std::int64_t determinant = 0;            // |V(-1)|
  std::int64_t vassiliev_v2 = 0;           // -V''(1)/6: the a2 coefficient of the Conway polynomial
  Eigen::Vector3d projection_direction = Eigen::Vector3d::UnitZ();
  double projection_margin = 0.0;
};

// points: the thread's nodes in order (metres, any scale), at least 2 distinct and all finite,
// else lapknot::InputError("thread", "points", ...). contact_pairs: link index pairs (i < j) known
// to touch (the physics self-collision); optional, they only add candidate pairs.
KnotReport classify_knot(std::span<const Eigen::Vector3d> points,
                         std::span<const std::pair<int, int>> contact_pairs = {},
                         const KnotOptions& options = {});

// The knot of a diagram (an unsimplified Gauss code, e.g. a projection's or the crossing
// tracker's): the steps of classify_knot after the projection. The projection fields and
// nodes_classified are left at their defaults.
KnotReport knot_of_diagram(const GaussCode& code, const KnotOptions& options = {});

// The surgical name of a factor list (KnotType::kOther when it is none of them).
KnotType surgical_name(const std::vector<KnotFactor>& factors);

}  // namespace lapknot::topology
