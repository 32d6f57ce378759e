#pragma once
// What a reader outside the real-time loop sees of a simulation (a viewer, a recorder, the knot
// tracker): a self-contained copy of one moment, handed over through a lock-free triple buffer so
// that the loop never waits for a reader and a reader never sees a half-written state.
#include <Eigen/Core>
#include <array>
#include <atomic>
#include <string>
#include <vector>

namespace lapknot::engine {

struct InstrumentView {
  bool present = false;
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();      // trocar point, world frame (m)
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();        // jaw hinge / tip, world frame (m)
  Eigen::Vector3d direction = Eigen::Vector3d(0, 0, -1);  // unit, from pivot into the body
  double roll = 0;                                      // rad about direction
  double jaw_opening = 0;                               // 0 closed .. 1 open
  double shaft_radius = 2.5e-3;                         // m (5 mm instruments)
  double jaw_length = 15e-3;                            // m
  Eigen::Vector3d force = Eigen::Vector3d::Zero();      // force fed back, world frame (N)
  int grasped_node = -1;                                // thread node held, -1 when none
  bool holds_needle = false;
};

struct PadView {
  bool present = false;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();     // m, world frame
  Eigen::Vector3d size = Eigen::Vector3d(0.06, 0.03, 0.01);  // m, box extents (x, y, z)
  std::vector<Eigen::Vector3d> marks;                   // target marks on the top face
  Eigen::Vector3d slit_start = Eigen::Vector3d::Zero(), slit_end = Eigen::Vector3d::Zero();
};

struct NeedleView {
  bool present = false;
  std::vector<Eigen::Vector3d> arc;                     // points along the curved needle, tip last
  double wire_diameter = 0.4e-3;
};

struct Snapshot {
  double t = 0;                                         // s, simulated
  std::vector<Eigen::Vector3d> thread;                  // node positions (m)
  std::vector<int> thread_parted;                       // links that have broken (drawn as a gap)
  double thread_diameter = 0.2e-3;                      // m
  std::array<InstrumentView, 2> instruments;            // left, right
  PadView pad;
  NeedleView needle;
  // Heads-up display.
  std::string exercise;
  double elapsed = 0;                                   // s since the task started
  std::string knot_summary;                             // e.g. "double (right), single (left)"
  std::string message;                                  // last warning or event ("slip", "breakage", ...)
  // The exercise as the trainee reads it, filled where the data exist (`lapknot view` with an
  // exercise, a session result); empty, zero or negative: not shown.
  std::string step;                                     // "throw 2 of 3: wrap the other way"
  double target_time = 0;                               // s, the exercise's time to beat (0: none)
  double force_limit = 0;                               // N, marked on the force bars (0: none)
  bool finished = false;                                // the attempt is over: show the score
  double score = -1;                                    // 0..100 once scored (< 0: not scored)
  bool passed = false;
  std::vector<std::string> score_reasons;               // the rubric's lines ("time 130 s > 112 s")
  std::string hint;                                     // what the trainee can do now ("Esc or Enter: end the attempt")
};

// Single writer, single reader. publish() copies into a free slot and swaps it in; latest() hands
// the reader the newest complete snapshot. No locks; the writer never blocks.
class SnapshotBuffer {
 public:
  void publish(const Snapshot& s) {
    Snapshot& slot = slots_[back_];
    slot = s;  // vector capacity is kept across publishes once warmed up
    back_ = middle_.exchange(back_ | kFresh) & kIndex;
  }
  // Returns true when a newer snapshot than the last one read was available.
  bool latest(Snapshot& out) {
    if (!(middle_.load() & kFresh)) {
      out = slots_[front_];
      return false;
    }
    front_ = middle_.exchange(front_) & kIndex;
    out = slots_[front_];
    return true;
  }

 private:
  static constexpr int kIndex = 3, kFresh = 4;
  std::array<Snapshot, 3> slots_;
  int back_ = 0, front_ = 1;
  std::atomic<int> middle_{2};
};

}  // namespace lapknot::engine
