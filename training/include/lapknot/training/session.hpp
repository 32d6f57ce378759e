#pragma once
// A training session: a scene, two instrument devices, the real-time loop, a recording; and what an
// assessment needs from it (the attempt trace, the knot as tied, throw by throw).
//
// The same function runs a live attempt (scripted, igtl or xitact devices) and re-runs a recorded
// one (replay devices): replay reproduces the physics bit for bit, so the trace and the knot of a
// recorded attempt can be rebuilt at any time and re-scored under a new rubric.
#include <array>
#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lapknot/assess/knot_classify.hpp"
#include "lapknot/assess/knot_sequence.hpp"
#include "lapknot/assess/knot_throws.hpp"
#include "lapknot/assess/trace.hpp"
#include "lapknot/engine/realtime.hpp"

namespace lapknot::training {

// Guidance for a session (hw/guidance.hpp, issue 31): per hand the device spec of its reference
// motion ("scripted:PATH", "replay:PATH#left"; "" = none) and the gains, level included. Recorded
// in the session's recording, so a replay guides exactly as the live run did.
struct GuidanceSpec {
  std::array<std::string, 2> reference;
  hw::GuidanceGains gains;
  bool active() const { return !reference[0].empty() || !reference[1].empty(); }
};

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
  engine::SnapshotBuffer* snapshots = nullptr;  // for a live viewer
  bool keep_snapshots = false;                  // a Snapshot per frame in the result (replay view)
  std::string exercise;                         // shown on the heads-up display
  const std::atomic<bool>* stop = nullptr;      // set from another thread to end the session
  // Set to a signal's number (SIGINT, SIGTERM) by the program's handler: the session ends at the
  // next tick boundary as one the trainee ended (SessionResult::ended_early, kept in the recording).
  const std::atomic<int>* stop_signal = nullptr;
  // A replay: how the recorded session was ended early ("" if it was not), from its recording.
  std::string recorded_end;
  // Called after every tick (e.g. a test checking each physics step); the loop is read-only.
  std::function<void(const engine::RealtimeLoop&)> on_tick;
  // Called after every accepted physics sub-step (a tick may take many: the simulator's adaptive
  // sub-steps) with the thread's state at its end, before that tick's on_tick; read-only.
  std::function<void(const physics::ThreadState&)> on_substep;
  GuidanceSpec guidance;                        // none by default
};

struct KnotOutcome {
  assess::KnotReport final;            // classification of the last state
  // The scored throws: the crossing tracker's, with the classifier's times, or the classifier's
  // where the two lists disagree (assess::scored_throws; the disagreement is in tracker_notes).
  std::vector<assess::Throw> throws;
  std::string summary;                 // "first throw double (right); second ..."
  double complete_time = -1;           // s: from here on the final knot type held (-1: no knot)
  // The crossing tracker (issue 23), run every tick and checked against the classifier at each
  // frame: its throw events, how many checks it passed, and what it got wrong (the classifier
  // wins: its type is adopted).
  std::vector<assess::ThrowEvent> tracked_events;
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
  bool coupled_instruments = false;  // the session ran the coupled instrument model (replayed with it)
  GuidanceSpec guidance;             // the guidance the session ran with (replayed with it)
  std::string ended_early;           // SessionResult::ended_early of the recorded session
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

// Knot security by physics: from the final state, the two free tails are pulled apart with
// `tension` newtons for `duration` seconds. Slip is how much further apart the tail ends moved
// than the thread's elastic stretch explains; a knot that falls apart (its type changes to
// unknot) is untied.
struct SecurityResult {
  double slip = 0;             // m
  bool untied = false;
  std::string type_after;
  bool completed = true;       // false when the physics stopped with a fault (reported, not hidden)
};
SecurityResult knot_security(const engine::Scene& scene, const physics::ThreadState& state,
                             double tension = 2.0, double duration = 0.3);

}  // namespace lapknot::training
