#pragma once
// Throws as events of the tracked crossing sequence (issue 23.2), at the rate of the tracker.
//
// A throw forms when the tracked knot gains a throw factor (3_1, 5_2, 7_2 = 1, 2, 3 wraps; sense
// right for positive crossings, see knot_classify.hpp) and the new knot has held for
// `settle_time`; a larger factor of the same sense replacing it is another wrap of that throw.
// The throw's crossings are the crossings of the reduced diagram (Reidemeister I/II removed)
// that no earlier throw owns; they are followed by id from step to step. A crossing is *held*
// when it is tight (its links in contact with each other) or one of its two strands lies against
// the tissue (a node of its link, give or take `pad_slack` links, in contact with the pad): a
// throw drawn down onto the pad presses its strands into the pad more than into each other. The
// throw is laid down when all of its crossings are held for `lay_time`, slips when, laid down,
// fewer than half of them stay held for `slip_time`, and is an air knot when the next throw
// forms, or the attempt ends, before it was ever laid down. A factor lost undoes its throw.
// Which instrument wrapped: in an instrument tie the wrapped instrument grasps the short tail and
// pulls it through the loop, so at the moment the throw forms it is the one holding the thread
// on the shorter side of the throw's crossings (unknown, -1, when the grasps do not say).
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "lapknot/topology/knot_throws.hpp"
#include "lapknot/topology/knot_tracker.hpp"

namespace lapknot::topology {

enum class ThrowEventKind { formed, wrapped, laid_down, slipped, air_knot, undone };
std::string_view throw_event_name(ThrowEventKind kind);  // "formed", "wrapped", "laid-down", ...

struct TrackedThrow {
  int wraps = 1;
  ThrowSense sense = ThrowSense::kRight;
  std::string factor;       // "3_1", "5_2*", ...
  int instrument = -1;      // index of the grasp that wrapped (0 left, 1 right), -1 unknown
  double formed_at = 0;     // s
  double laid_at = -1;      // s, the first time it was laid down (-1: never)
  bool laid = false;        // laid down now
  bool undone = false;
  int slips = 0;            // times it slipped after being laid down
  std::vector<int> crossing_ids;  // CrossingTracker ids of its crossings
  int tight = 0;                  // of those, tight at the last step
  int held = 0;                   // of those, held (tight or against the pad) at the last step
};

struct ThrowEvent {
  double time = 0;
  ThrowEventKind kind = ThrowEventKind::formed;
  int throw_index = 0;      // into ThrowSequence::throws()
  TrackedThrow state;       // the throw as it was at the event
  KnotType knot_type = KnotType::kUnknot;  // the tracked knot at the event
  std::string gauss;        // the tracker's Gauss code at the event (CrossingTracker::gauss_text)
  std::vector<int> tight_crossings;  // crossing numbers (1-based, as in gauss) that were tight
};

struct ThrowSequenceOptions {
  double settle_time = 0.02;  // s a new knot must hold before it counts (transients while wrapping)
  double lay_time = 0.01;     // s all of a throw's crossings must stay tight to be laid down
  double slip_time = 0.02;    // s fewer than half of them must stay loose to count as a slip
  // A crossing of link a is against the pad when a pad-contact node lies within this many links
  // of link a's two nodes.
  int pad_slack = 1;
};

class ThrowSequence {
 public:
  explicit ThrowSequence(ThrowSequenceOptions options = {});

  // After each CrossingTracker::update. grasped_nodes[i]: the thread node instrument i holds
  // (-1: none); may be empty. pad_nodes: the thread nodes in contact with the tissue pad this step
  // (any order; out-of-range ones are ignored); may be empty.
  void observe(const CrossingTracker& tracker, std::span<const int> grasped_nodes = {},
               std::span<const int> pad_nodes = {});
  // The attempt ended: the last throw, if never laid down, is an air knot.
  void finish(const CrossingTracker& tracker);

  const std::vector<TrackedThrow>& throws() const { return throws_; }
  const std::vector<ThrowEvent>& events() const { return events_; }
  // The latest throw that is not undone, nullptr if none.
  const TrackedThrow* current() const;
  // What a HUD shows of it: "throw 2 single (left), laid down" (or "loose", or "slipped" when it
  // was laid down and is no longer); empty when there is no throw.
  std::string current_text() const;

 private:
  void accept(const CrossingTracker& tracker, std::span<const int> grasped_nodes);
  void assign_crossings(const CrossingTracker& tracker, TrackedThrow& t);
  void refresh_crossings(const CrossingTracker& tracker);
  void follow_tightness(const CrossingTracker& tracker);
  bool on_pad(int link) const;
  void record(const CrossingTracker& tracker, ThrowEventKind kind, int index);
  int wrapping_instrument(const CrossingTracker& tracker, const TrackedThrow& t, std::span<const int> grasped_nodes) const;

  ThrowSequenceOptions options_;
  std::vector<std::string> stable_factors_;
  std::vector<std::string> candidate_factors_;
  double candidate_since_ = -1;
  std::vector<TrackedThrow> throws_;
  std::vector<double> tight_since_, loose_since_;  // per throw, -1 when not so
  std::vector<ThrowEvent> events_;
  std::vector<char> pad_;  // per node: in contact with the pad at the last step
};

// The throws an attempt is scored on (issue 23): the tracked throws (not undone, in the order
// they formed) with their sense, wraps, wrapping instrument, laid down or air knot and slips,
// checked against the classifier's (`reference`, ThrowTracker::throws()), which wins on a
// disagreement. Each reference throw is matched, in order, to the next tracked throw of the same
// factor. When every throw matches and none is left over, the list is the tracked one; each
// throw's `time` stays the classifier's (the instant its knot type held: the task time and the
// score are unchanged) and `formed_at` is the tracker's. Otherwise the list is the reference,
// the matched throws carrying the tracker's state, and `disagreement` (if given) says how the
// two lists differ; it is left empty when they agree.
std::vector<Throw> scored_throws(std::span<const Throw> reference, std::span<const TrackedThrow> tracked,
                                 std::string* disagreement = nullptr);

}  // namespace lapknot::topology
