#pragma once
// The knot diagram of a moving thread, kept up to date from one physics step to the next (issue 23).
//
// The thread is closed at infinity and seen along one fixed direction, the classifier's first
// candidate (the one classify_knot uses whenever that view is clear of degeneracies), so the
// tracker's diagram is exactly project_thread's for that direction. What is incremental is how
// the crossings are found and how the knot type follows them:
//   - broad phase: the physics' sphere tree (physics::SphereTree, the seed paper's FindCollision)
//     built over the links' pictures, each leaf a disc padded by half the reach; the pairs it
//     reports stay valid until some node has moved half the reach in the picture, so it is
//     rebuilt every few steps, not every step. The closure's rays and leads move with the ends
//     and are tested against every link each step (one side test per node).
//   - each crossing keeps an id while it persists, also when it slides onto a neighbouring link;
//     a crossing that appears or vanishes is explained as a Reidemeister I (a kink: its two
//     passes follow each other) or II (a bigon with its partner) move, and a change of order along
//     the curve as a Reidemeister III move. None of them changes the knot, so the type is kept.
//   - an over/under that flips (a strand passed through the other in the picture's depth: the
//     thread through itself, or an end's ray through the thread as the end is pulled through a
//     loop), a sign that changes, or a change that is none of the moves above, is ambiguous: the
//     knot type is then evaluated again from the tracked diagram (knot_of_diagram).
// Tight crossings are those whose two links the physics reports in contact (Simulator::contacts()
// pairs, give or take `contact_slack` links): the physics' 3-D pairs cannot find crossings (a
// strand 5 cm above another crosses it in the picture), but they tell a throw laid down from an
// air knot.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lapknot/topology/knot_classify.hpp"
#include "lapknot/topology/knot_diagram.hpp"
#include "lapknot/topology/knot_projection.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/physics/sphere_tree.hpp"

namespace lapknot::topology {

struct CrossingTrackerOptions {
  // Toward the viewer; need not be unit. Default: candidate_projection_directions().front().
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  // Picture-plane distance (m) within which link pairs are watched; the broad phase is rebuilt
  // when a node has moved half of it since the last build. Larger: fewer rebuilds, more pairs.
  // 2 mm costs the least on 120-node, 0.3 m sutures moving 0.1 mm per step (a build every ~16
  // steps; docs/performance.md). Any value gives the same crossings, only the cost differs.
  double reach = 2e-3;
  // A crossing of links a and b is tight when the contact pairs hold (i, j) with |i - a| and
  // |j - b| at most this (the contact point and the crossing need not be on the same link).
  int contact_slack = 1;
  // A crossing whose links move by at most this many links in a step keeps its id.
  int slide_links = 2;
  KnotOptions knot;  // for evaluating the type
};

struct TrackedCrossing {
  int id = 0;                  // kept while the crossing persists
  int segment_a = 0;           // segments of the closed curve, a < b; a segment >= link_count()
  int segment_b = 0;           // is part of the closure at infinity
  double fraction_a = 0, fraction_b = 0;  // where along each segment
  bool a_over = false;         // segment a passes over
  int sign = 1;                // +1 right-handed
  bool tight = false;          // both links are thread links the physics reports in contact
  double since = 0;            // s, when it appeared
};

// What one update saw, by kind of change.
struct DiagramChange {
  int appeared = 0, vanished = 0;   // crossings
  int slid = 0;                     // crossings that moved onto another link and kept their id
  int reidemeister_1 = 0;           // appearances and vanishings explained as kinks
  int reidemeister_2 = 0;           // ... as bigons (counted per pair)
  bool reordered = false;           // persisting crossings met in another order (Reidemeister III)
  int flipped = 0;                  // over/under changed: the knot may have changed
  bool unexplained = false;         // anything else (a sign change, an unmatched crossing)
  bool evaluated = false;           // the type was evaluated again this update
  bool type_changed = false;
  bool rebuilt_broad_phase = false;
};

struct CrossingTrackerStats {
  long updates = 0;
  long evaluations = 0;       // knot type evaluated from the diagram (first update included)
  long broad_phase_builds = 0;
  long unexplained = 0;       // updates whose change was ambiguous
  long flips = 0;
  long adopted = 0;           // times the classifier's type replaced the tracker's (adopt())
  long watched_pairs = 0;     // link pairs the broad phase handed over at its last build
};

class CrossingTracker {
 public:
  explicit CrossingTracker(CrossingTrackerOptions options = {});

  // One step: the thread's nodes (at least 2, finite and no two consecutive equal, else
  // lapknot::InputError naming "thread"/"points[i]") and the physics' contact pairs (link index
  // pairs; out-of-range ones are ignored). A change of node count starts the tracking afresh.
  const DiagramChange& update(double time, std::span<const Eigen::Vector3d> points,
                              std::span<const std::pair<int, int>> contact_pairs = {});
  void reset();

  // The crossings, in order of their first pass along the closed curve (from the thread's node 0).
  const std::vector<TrackedCrossing>& crossings() const { return crossings_; }
  // The signed Gauss code; crossing k of it is crossings()[k].
  const GaussCode& gauss_code() const { return code_; }
  // "O1+ U2- ...": each pass along the curve, O(ver) or U(nder), crossing number (1-based, as in
  // crossings()), its sign.
  std::string gauss_text() const;
  int tight_count() const;
  // The knot of the tracked diagram; type "unknot" before the first update.
  const KnotReport& knot() const { return knot_; }
  const DiagramChange& last_change() const { return change_; }
  const CrossingTrackerStats& stats() const { return stats_; }
  int link_count() const { return link_count_; }
  const Eigen::Vector3d& direction() const { return direction_; }
  double time() const { return time_; }

  // The reference (classify_knot, run at its check interval) disagreed: take its answer.
  void adopt(const KnotReport& reference);

 private:
  bool project(std::span<const Eigen::Vector3d> points);  // true: the broad phase is stale
  // Corner s of the closed curve as close_at_infinity lays it out (the circle's inner corners are
  // never asked for: no crossing test involves them).
  const Eigen::Vector3d& point(int s) const {
    const int n = link_count_ + 1;
    if (s < n) return view_[static_cast<std::size_t>(s)];
    if (s == n) return closure_.far_last;
    if (s == n + 1) return closure_.circle_last;
    if (s == n + 13) return closure_.circle_first;
    if (s == n + 14) return closure_.far_first;
    LAPKNOT_ASSERT(s == n + 15, "an inner corner of the closure circle is never asked for");
    return view_.front();
  }
  void build_broad_phase();
  void find_crossings();
  void match_and_explain();
  // match_and_explain's steps, in the order it runs them.
  void carry(std::size_t previous, std::size_t found, bool swapped);
  void match_same_pairs();
  void match_slid_pairs();
  void number_new_crossings();
  void list_appeared_and_vanished();
  void explain_changes();
  void explain_appearances(std::vector<int>& unmatched, const GaussCode& code, const std::vector<TrackedCrossing>& list);
  void mark_tight(std::span<const std::pair<int, int>> contact_pairs);
  void rebuild_code(std::vector<TrackedCrossing>& list, GaussCode& code);
  void evaluate();

  CrossingTrackerOptions options_;
  Eigen::Vector3d direction_;
  Eigen::Matrix3d frame_;
  int link_count_ = 0;
  double time_ = 0;
  bool started_ = false;
  int next_id_ = 0;

  // Workspace, sized on the first update and reused (no allocation in a step after warm-up, bar
  // the evaluation of a new knot type).
  std::vector<Eigen::Vector3d> view_;      // nodes in the view frame
  ClosureEnds closure_;                    // the closure's corners, view frame
  std::vector<Eigen::Vector2d> built_at_;  // node pictures when the broad phase was built
  physics::SphereTree tree_;
  std::vector<physics::LinkPair> pairs_;   // link pairs whose padded discs overlapped
  std::vector<double> side_;               // node sides of a closure segment's line

  std::vector<TrackedCrossing> crossings_, found_;  // this step's (after matching), and raw
  GaussCode code_, found_code_;
  // Scratch of the matching and of the Gauss code (sizes follow the crossing count).
  std::vector<int> match_of_previous_;     // for each previous crossing: index in found_, or -1
  std::vector<char> taken_, done_;
  std::vector<int> appeared_ids_, appeared_, vanished_, number_;
  std::vector<std::pair<double, int>> order_;  // (parameter along the curve, pass)
  std::vector<TrackedCrossing> sorted_;
  std::vector<std::pair<int, bool>> before_, after_;
  std::vector<std::array<int, 2>> at_;
  std::vector<int> first_partner_, partners_, fill_;  // contact pairs by lower link (mark_tight)
  DiagramChange change_;
  CrossingTrackerStats stats_;
  KnotReport knot_;
};

}  // namespace lapknot::topology
