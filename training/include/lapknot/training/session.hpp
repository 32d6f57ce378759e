#pragma once
// A training session: a scene, two instrument devices, the real-time loop, a recording; and what an
// assessment needs from it (the attempt trace, the knot as tied, throw by throw).
//
// The same function runs a live attempt (scripted, igtl or xitact devices) and re-runs a recorded
// one (replay devices): replay reproduces the physics bit for bit, so the trace and the knot of a
// recorded attempt can be rebuilt at any time and re-scored under a new rubric.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lapknot/topology/knot_classify.hpp"
#include "lapknot/topology/knot_sequence.hpp"
#include "lapknot/topology/knot_throws.hpp"
#include "lapknot/assess/trace.hpp"
#include "lapknot/engine/realtime.hpp"

namespace lapknot::curriculum {
struct Exercise;
}

namespace lapknot::training {

// Guidance for a session (hw/guidance.hpp, issue 31): per hand the device spec of its reference
// motion ("scripted:PATH", "replay:PATH#left", "planned:PLAN": the virtual trainee's path for a
// throw plan on the session's scene, training/tying.hpp; "" = none) and the gains, level and event
// cues included. Recorded
// in the session's recording, so a replay guides exactly as the live run did.
// A reference spec "planned:PLAN" (a throw plan, training::parse_throw_plan): both hands follow the
// virtual trainee's path for PLAN on the session's scene (training::planned_reference).
inline constexpr std::string_view kPlannedReference = "planned:";

struct GuidanceSpec {
  std::array<std::string, 2> reference;
  hw::GuidanceGains gains;
  hw::CueGains cues;  // the event cues' gains (hw/cues.hpp), recorded too
  bool active() const { return !reference[0].empty() || !reference[1].empty(); }
};

// When an exercise's goal is met the session ends by itself (issue 26.1): the required knot tied
// (the classifier's reading of the thread at a knot-tracker frame, as the attempt is scored) with
// both instruments off the thread, or the needle handed over the required number of times and held
// by the required instrument alone; either held for settle_s, so that a knot still being dressed
// or a needle caught for a moment by both jaws does not end the attempt.
struct SessionGoal {
  std::optional<KnotType> knot;  // the required knot type; none = no knot asked
  int needle_transfers = 0;  // hand-offs of the needle between the instruments (0: none asked)
  int needle_holder = -1;    // the instrument that must hold it at the end (-1: either)
  double settle_s = 0.5;     // s the goal must hold before the session ends
  bool active() const { return knot || needle_transfers > 0; }
  std::string describe() const;  // "square knot tied, both instruments off the thread for 0.5 s"
};
// The goal of an exercise: its required knot, or the needle hand-offs and the holder its rubric asks
// (criteria on needle.transfers and left/right.holds_needle_at_end); none when it asks neither.
SessionGoal exercise_goal(const curriculum::Exercise& exercise);

// Watches a session for its goal, a tick at a time (GL-free and physics-free, so testable alone).
class GoalWatch {
 public:
  explicit GoalWatch(SessionGoal goal) : goal_(std::move(goal)) {}
  // Every tick: which instruments hold the thread and which the needle.
  void observe_tick(double t, const std::array<bool, 2>& holds_thread, const std::array<bool, 2>& holds_needle);
  // Every knot-tracker frame: the classifier's knot type of the thread ("" when unread: parted).
  void observe_knot(double t, KnotType type);
  bool met() const { return met_; }
  int needle_transfers() const { return transfers_; }
  const SessionGoal& goal() const { return goal_; }

 private:
  SessionGoal goal_;
  bool met_ = false;
  double free_since_ = -1;   // both off the thread since (-1: not now)
  double knot_since_ = -1;   // the required knot read since (-1: not now)
  int holder_ = -1;          // the instrument last holding the needle alone
  double held_alone_since_ = -1;
  int transfers_ = 0;
};

// Why a person ended the session, set from another thread (the live window's): the session ends at
// the next tick boundary as one the trainee ended, as on a signal.
enum class EndRequest : int { none = 0, key = 1, window_closed = 2 };


struct SessionSpec {
  std::string scene_path;
  std::array<std::string, 2> devices;  // "scripted:PATH", "replay:PATH#left", ... ("" = none)
  // Devices made by the caller (open, owned by the caller), used where `devices` is empty.
  std::array<hw::InstrumentDevice*, 2> device_objects{};
  std::string record_path;             // "" = no recording
  const hw::RecordingKey* recording_key = nullptr;  // signs the recording (hw/recording_key.hpp); nullptr: unsigned
  bool paced = false;                  // to the wall clock (a trainee), else as fast as possible
  double max_duration = 600;           // s (the FLS cutoff)
  double frame_interval = 0.01;        // s between knot-tracker frames (100 Hz)
  engine::LoopOptions loop;
  engine::SnapshotBuffer* snapshots = nullptr;  // for a live viewer (every loop.snapshot_every ticks)
  bool keep_snapshots = false;                  // a Snapshot per frame in the result (replay view)
  std::string exercise;                         // shown on the heads-up display
  // Called on the session's thread on each snapshot it publishes to `snapshots` or keeps, after its
  // own HUD fields (exercise, the throws so far and the one forming): the caller's (the step after
  // throws_formed throws, the target, the force limit, the last event's message; LiveHud).
  std::function<void(engine::Snapshot&, const engine::RealtimeLoop&, std::size_t throws_formed)> on_snapshot;
  const std::atomic<bool>* stop = nullptr;      // set from another thread to end the session
  // Set to a signal's number (SIGINT, SIGTERM) by the program's handler: the session ends at the
  // next tick boundary as one the trainee ended (SessionResult::ended_early, kept in the recording).
  const std::atomic<int>* stop_signal = nullptr;
  const std::atomic<int>* end_request = nullptr;  // an EndRequest, from the live window
  // The exercise's goal: met, the session ends ("goal met"). None by default: a scripted run ends
  // as its script does, so its results and hashes are unchanged (run/train turn it on for live
  // devices, and with --end-on-goal yes).
  SessionGoal goal;
  // A device's end-of-attempt button (hw::kEndAttemptButton: a device button, a scripted
  // keyframe's "buttons", OpenIGTLink STRING "end=1") ends the session as the trainee's. On by default; a replay
  // ends where its recording does either way.
  bool end_on_button = true;
  // A replay: how the recorded session was ended early ("" if it was not), and why it ended
  // ("goal met", "duration", ...; "" in recordings made before it was recorded), from its recording.
  std::string recorded_end;
  std::string recorded_end_reason;
  // Called after every tick (e.g. a test checking each physics step); the loop is read-only.
  std::function<void(const engine::RealtimeLoop&)> on_tick;
  // Called after every accepted physics sub-step (a tick may take many: the simulator's adaptive
  // sub-steps) with the thread's state at its end, before that tick's on_tick; read-only.
  std::function<void(const physics::ThreadState&)> on_substep;
  GuidanceSpec guidance;                        // none by default
};

struct KnotOutcome {
  topology::KnotReport final;          // classification of the last state
  // The scored throws: the crossing tracker's, with the classifier's times, or the classifier's
  // where the two lists disagree (topology::scored_throws; the disagreement is in tracker_notes).
  std::vector<topology::Throw> throws;
  std::string summary;                 // "first throw double (right); second ..."
  double complete_time = -1;           // s: from here on the final knot type held (-1: no knot)
  // The crossing tracker (issue 23), run every tick and checked against the classifier at each
  // frame: its throw events, how many checks it passed, and what it got wrong (the classifier
  // wins: its type is adopted).
  std::vector<topology::ThrowEvent> tracked_events;
  int tracker_checks = 0;
  int tracker_disagreements = 0;
  std::vector<std::string> tracker_notes;  // the first few disagreements and faults
};

struct SessionResult {
  engine::Scene scene;
  std::string scene_hash;              // content hash of the scene file
  engine::LoopStats stats;
  std::vector<engine::LoopEvent> events;
  physics::ThreadState final_state;
  std::uint64_t state_hash = 0;
  assess::AttemptTrace trace;
  KnotOutcome knot;
  std::vector<engine::Frame> frames;   // thread every frame_interval (points, contacts)
  std::vector<engine::Snapshot> snapshots;  // with keep_snapshots: the whole scene every frame
  // Guidance (when spec.guidance is active): its level and each hand's statistics.
  bool guided = false;
  double guidance_level = 0;
  std::array<hw::GuidanceStats, 2> guidance;
  double tick = 1e-3;                  // s, the loop's tick (for the guidance times)
  // "ended by the trainee (SIGINT) at 3.214 s" when a signal ended the session (or, replayed, the
  // recorded session); "" when it ran to its own end (duration, the streams' end, the fault limit).
  std::string ended_early;
  // Why the session ended: "goal met", "duration", "devices ended", "fault limit", "recording
  // failed", "tick failed", "SIGINT", "SIGTERM", "key", "window closed", "end button"; a replay
  // reports the recorded session's (its own ending is the recorded tick count).
  std::string end_reason;
  std::string goal_text;  // when the goal was met: SessionGoal::describe() and when
};

// Throws InputError for a bad scene, device spec or recording.
SessionResult run_session(const SessionSpec& spec);

// For replaying a recording: the scene it was made with (recorded as an event), and its recorded
// final state hash. Throws InputError when the recording names no scene.
struct RecordingInfo {
  std::string scene_path;
  std::string scene_hash;
  std::optional<std::uint64_t> final_state_hash;
  std::vector<std::string> instrument_names;
  std::vector<std::string> instrument_kinds;  // each one's device kind ("none": it had no device)
  bool coupled_instruments = false;  // the session ran the coupled instrument model (replayed with it)
  GuidanceSpec guidance;             // the guidance the session ran with (replayed with it)
  std::string ended_early;           // SessionResult::ended_early of the recorded session
  std::string end_reason;            // SessionResult::end_reason of the recorded session ("": older)
  // Complete: the file ends with the end record the writer adds at close. Without it the attempt
  // was cut short (crash, power cut, a copy stopped early): replayable up to valid_bytes, never
  // to be scored as if whole.
  bool complete = false;
  std::size_t valid_bytes = 0;
  std::size_t tick_records = 0;
  std::optional<double> recorded_seconds;  // tick_records at the header's tick rate
  // "the recording is incomplete: ..." for messages; empty when complete.
  std::string incomplete_reason() const;
};
RecordingInfo recording_info(const std::string& recording_path);
// The spec that replays a recording: its scene (or scene_override), a replay device per recorded
// instrument, and at most the recorded time plus a second (bad input: InputError naming the field).
SessionSpec replay_spec(const std::string& recording_path, const std::string& scene_override = "");

}  // namespace lapknot::training
