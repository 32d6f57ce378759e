#pragma once
// Throws over time: follow an attempt frame by frame and report how the knot was built.
//
// Each frame is classified; a new classification must hold for `stable_frames` frames in a row
// before it is believed (a thread being wrapped passes through transient states). When the stable
// factor list gains a multiple-throw factor (3_1, 5_2, 7_2 = 1, 2, 3 wraps) a throw is recorded
// with its wrap count and sense (right = unstarred, see knot_classify.hpp); a factor that grows
// from one wrap count to a larger one of the same sense upgrades the latest such throw; a factor
// that disappears undoes a throw. Anything else (a figure-eight appears, two factors change at
// once) is noted, and the throws are then re-read from the factors in table order.
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lapknot/topology/knot_classify.hpp"

namespace lapknot::topology {

struct ThrowTrackerOptions {
  int stable_frames = 3;  // frames a new classification must persist before it counts
  KnotOptions knot;
};

struct Throw {
  double time = 0.0;        // s, the first frame of the stable state that completed the throw
  int wraps = 1;            // 1 single, 2 double (surgeon's), 3 triple
  ThrowSense sense = ThrowSense::kRight;
  bool alternates = false;  // opposite sense to the previous throw (false for the first)
  std::string factor;       // the knot factor it added: "3_1", "5_2*", ...
  // From the crossing tracker (scored_throws in knot_sequence.hpp; unset for a throw it did not
  // follow): whether it did, when it formed there, the instrument wrapped round (0 left, 1 right,
  // -1 unknown), when it was first laid down (-1: never, an air knot) and how often it slipped.
  bool tracked = false;
  double formed_at = -1;    // s
  int instrument = -1;
  double laid_at = -1;      // s
  bool air_knot = false;    // tracked and never laid down
  int slips = 0;
};

class ThrowTracker {
 public:
  explicit ThrowTracker(ThrowTrackerOptions options = {});

  // Classifies one frame; returns true when the stable knot changed with it.
  bool add_frame(double time, std::span<const Eigen::Vector3d> points,
                 std::span<const std::pair<int, int>> contact_pairs = {});

  const std::vector<Throw>& throws() const { return throws_; }
  const KnotReport& current() const { return stable_; }  // the last stable classification
  const KnotReport& last_frame() const { return last_; }  // the last frame's, stable or not
  const std::vector<std::string>& notes() const { return notes_; }
  int frames() const { return frames_; }
  // What an instructor reads, e.g. "first throw single (right); second throw single, same hand:
  // granny".
  std::string summary() const;

 private:
  void accept(double time, const KnotReport& report);
  void refresh_alternation();

  ThrowTrackerOptions options_;
  KnotReport stable_;
  KnotReport last_;
  std::vector<std::string> stable_factors_;
  std::vector<std::string> candidate_factors_;
  KnotReport candidate_;
  double candidate_time_ = 0.0;
  int candidate_count_ = 0;
  int frames_ = 0;
  std::vector<Throw> throws_;
  std::vector<std::string> notes_;
};

// The report's factor names, sorted (a multiset), and a minus b of two such lists.
std::vector<std::string> sorted_factor_names(const KnotReport& report);
std::vector<std::string> factors_minus(const std::vector<std::string>& a, const std::vector<std::string>& b);

// Wrap count of a throw factor ("3_1*" -> 1, "5_2" -> 2, "7_2" -> 3), 0 if it is not one.
int throw_wraps(const std::string& factor);
// Sense of a throw factor: kLeft for a starred (mirror) factor ("3_1*"), kRight otherwise.
ThrowSense throw_sense(const std::string& factor);

}  // namespace lapknot::topology
