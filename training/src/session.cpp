#include "lapknot/training/session.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <limits>
#include <csignal>
#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <ctime>

#include "lapknot/assess/error_metrics.hpp"
#include "lapknot/common/content_hash.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/common/input_file.hpp"
#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/hw/guidance.hpp"
#include "lapknot/hw/recording.hpp"
#include "lapknot/physics/forces.hpp"
#include "lapknot/training/tying.hpp"

namespace lapknot::training {

using Vec3 = engine::Vec3;

namespace {

// Session-level events in a recording (EventKind::custom): which scene, its hash, the end state.
constexpr std::uint32_t kSceneEvent = 1, kSceneHashEvent = 2, kStateHashEvent = 3;
// The instrument model the loop ran (engine::LoopOptions::couple_instruments): a replay must run
// the same one to reproduce the physics.
constexpr std::uint32_t kInstrumentModelEvent = 4;
// Guidance (issue 31): its gains ("mode=... k=... c=... max=... level=... ahead=..."), and per
// instrument (the event's instrument) the device spec of its reference. A replay guides as the live
// run did, so the forces it sends are the recorded ones bit for bit.
constexpr std::uint32_t kGuidanceEvent = 5, kGuidanceReferenceEvent = 6;
// The event cues' gains (hw::CueGains) of a guided session, every number round-trip exact: a
// replay taps and buzzes as the live run did. A recording without it cued with the defaults.
constexpr std::uint32_t kCueGainsEvent = 9;
// A session a signal ended (SessionResult::ended_early): its text, so that a replay, `assess` and
// `rescore` know the attempt was cut short by the trainee.
constexpr std::uint32_t kEndedEarlyEvent = 7;
// Why the session ended (SessionResult::end_reason), so that a replay reports the recorded ending.
constexpr std::uint32_t kEndReasonEvent = 8;
// The longest reference read: an hour at the tick rate (a recording that long is 0.7 GB itself).
constexpr double kMaxReferenceSeconds = 3600;

std::string guidance_text(const hw::GuidanceGains& g) {
  char text[256];
  std::snprintf(text, sizeof text, "mode=%s k=%.17g c=%.17g max=%.17g level=%.17g ahead=%.17g",
                std::string(hw::to_string(g.mode)).c_str(), g.stiffness_N_per_m, g.damping_Ns_per_m, g.max_force_N,
                g.level, g.look_ahead_s);
  return text;
}

hw::GuidanceGains parse_guidance_text(const std::string& text, const std::string& recording_path) {
  hw::GuidanceGains g;
  char mode[32] = {0};
  if (std::sscanf(text.c_str(), "mode=%31s k=%lg c=%lg max=%lg level=%lg ahead=%lg", mode, &g.stiffness_N_per_m,
                  &g.damping_Ns_per_m, &g.max_force_N, &g.level, &g.look_ahead_s) != 6 ||
      !hw::guidance_mode_from_string(mode)) {
    throw InputError(recording_path, "events: guidance", "'" + text + "' is not a guidance record");
  }
  g.mode = *hw::guidance_mode_from_string(mode);
  hw::validate_guidance_gains(g, recording_path, "events: guidance: ");
  return g;
}

std::string cue_text(const hw::CueGains& g) {
  // Shortest round-trip form (std::to_chars): the whole record stays well inside an event's 255 bytes.
  std::string text = g.enabled ? "on=1" : "on=0";
  const auto add = [&text](const char* key, double value) {
    char number[32];
    const auto end = std::to_chars(number, number + sizeof number, value).ptr;
    text += std::string(" ") + key + "=" + std::string(number, end);
  };
  add("detent", g.detent_N);
  add("detent_s", g.detent_s);
  add("vibration", g.vibration_N);
  add("hz", g.vibration_Hz);
  add("warn", g.warn_fraction);
  add("release", g.release_fraction);
  add("fade", g.fade_s);
  add("square", g.square_N);
  add("square_s", g.square_s);
  return text;
}

hw::CueGains parse_cue_text(const std::string& text, const std::string& recording_path, double tick) {
  hw::CueGains g;
  int on = 0;
  if (std::sscanf(text.c_str(), "on=%d detent=%lg detent_s=%lg vibration=%lg hz=%lg warn=%lg release=%lg fade=%lg square=%lg square_s=%lg",
                  &on, &g.detent_N, &g.detent_s, &g.vibration_N, &g.vibration_Hz, &g.warn_fraction, &g.release_fraction,
                  &g.fade_s, &g.square_N, &g.square_s) != 10 ||
      (on != 0 && on != 1)) {
    throw InputError(recording_path, "events: cues", "'" + text + "' is not a cue gains record");
  }
  g.enabled = on == 1;
  hw::validate_cue_gains(g, tick, recording_path, "events: cues: ");
  return g;
}

std::string read_file(const std::string& path) { return read_input_file(path, "scene file"); }

std::string signal_name(int signal) {
  if (signal == SIGINT) return "SIGINT";
  if (signal == SIGTERM) return "SIGTERM";
  std::string name = "signal ";
  name += std::to_string(signal);
  return name;
}

// The final state hash a recording stores: exactly 16 hexadecimal digits (as written by
// run_session), else the recording is bad input (issue 28.9: it was an internal error).
std::uint64_t parse_state_hash(const std::string& text, const std::string& recording_path) {
  std::uint64_t value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value, 16);
  if (text.size() != 16 || error != std::errc() || end != text.data() + text.size()) {
    throw InputError(recording_path, "events: final state hash", "'" + text + "' is not 16 hexadecimal digits");
  }
  return value;
}

assess::Vec3 arr(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

assess::EventKind to_assess(hw::EventKind kind) {
  switch (kind) {
    case hw::EventKind::grasp: return assess::EventKind::grasp;
    case hw::EventKind::release: return assess::EventKind::release;
    case hw::EventKind::puncture: return assess::EventKind::puncture;
    case hw::EventKind::avulsion: return assess::EventKind::avulsion;
    case hw::EventKind::breakage: return assess::EventKind::thread_breakage;
    default: return assess::EventKind::fault;
  }
}

std::vector<std::pair<int, int>> contact_pairs(const physics::Simulator& sim) {
  std::vector<std::pair<int, int>> pairs;
  for (const auto& c : sim.contacts()) pairs.emplace_back(c.link_a, c.link_b);
  return pairs;
}

// The knot in a thread that may have parted: each piece is classified on its own (its own contact
// pairs, numbered from its first link), and the piece with the most crossings is the knot reported.
// A whole thread is one piece, classified as it is.
topology::KnotReport classify_pieces(const physics::ThreadState& state, const std::vector<std::pair<int, int>>& pairs) {
  if (state.parted.empty()) return topology::classify_knot(state.position, pairs);
  topology::KnotReport best;
  for (const auto& [first, last] : state.pieces()) {
    if (last - first < 2) continue;
    const std::span<const Vec3> points(state.position.data() + first, static_cast<std::size_t>(last - first + 1));
    std::vector<std::pair<int, int>> own;
    for (const auto& [a, b] : pairs) {
      if (a >= first && a < last && b >= first && b < last) own.emplace_back(a - first, b - first);
    }
    topology::KnotReport report = topology::classify_knot(points, own);
    if (report.crossings > best.crossings) best = std::move(report);
  }
  return best;  // unknot when no piece is long enough to hold one
}

// How a person ends a session (issue 26.1), each seen at a tick boundary: a signal (SIGINT,
// SIGTERM), the live window (a key, or the window closed), or a device's end button (hw::kEndAttemptButton:
// a button, a scripted keyframe, OpenIGTLink STRING "end=1"). The button is read from the
// guarded sample, which a replay reproduces, so a replay ends at the same tick.
class PersonEnding {
 public:
  // Before a tick: true when a signal or the window asks for the end.
  bool poll(const SessionSpec& spec) {
    if (spec.stop_signal && signal_ == 0) signal_ = spec.stop_signal->load();
    if (spec.end_request && request_ == 0) request_ = spec.end_request->load();
    return ended();
  }
  // After a tick: a device's end button.
  void read_buttons(const engine::RealtimeLoop& loop) {
    for (int i = 0; i < 2 && button_ < 0; ++i) {
      if (loop.has_device(i) && (loop.sample(i).buttons & hw::kEndAttemptButton) != 0) button_ = i;
    }
  }
  bool ended() const { return signal_ != 0 || request_ != 0 || button_ >= 0; }
  // stats.stopped_because: "SIGINT", "key", "window closed", "end button".
  std::string reason() const {
    if (signal_ != 0) return signal_name(signal_);
    if (request_ == static_cast<int>(EndRequest::key)) return "key";
    if (request_ != 0) return "window closed";
    return "end button";
  }
  // In the trainee's words, for "ended by the trainee (...) at T s".
  std::string how() const {
    if (signal_ != 0) return signal_name(signal_);
    if (request_ == static_cast<int>(EndRequest::key)) return "key";
    if (request_ != 0) return "window closed";
    return button_ == 0 ? "end button, left" : "end button, right";
  }

 private:
  int signal_ = 0;
  int request_ = 0;
  int button_ = -1;
};

// The crossing tracker beside the classifier (issue 23): stepped every tick on the whole thread
// with the simulator's contact pairs and the nodes against the pad, checked against the
// classifier at each frame (the classifier wins). Its throws are the ones scored (where the
// classifier's list agrees: topology::scored_throws). It only reads the loop's state, so the
// physics runs as without it.
struct TrackedKnot {
  topology::CrossingTracker tracker;
  topology::ThrowSequence sequence;
  std::vector<std::pair<int, int>> pairs;
  std::vector<int> pad_nodes;
  double pad_reach = 0;  // m: a node this close to the pad's box is in contact (see pad_contacts)
  KnotOutcome* out = nullptr;
  bool stepped = false;

  // The nodes touching the pad: within the environment's contact layer of the box (a thread
  // radius plus its one-radius penalty skin: where the pad pushes on a node). A mesh pad is not
  // read (no bundled scene has one): its throws are laid down by their own contacts only.
  void pad_contacts(const engine::RealtimeLoop& loop) {
    pad_nodes.clear();
    const physics::Environment* env = loop.environment();
    if (!env || !env->definition().pad || !env->definition().pad->mesh_file.empty()) return;
    const physics::PadDefinition& pad = *env->definition().pad;
    const auto& position = loop.state().position;
    for (std::size_t i = 0; i < position.size(); ++i) {
      if (physics::box_distance(pad.centre, pad.size, position[i]).distance < pad_reach) pad_nodes.push_back(static_cast<int>(i));
    }
  }

  void note(const std::string& text) {
    if (out->tracker_notes.size() < 10) out->tracker_notes.push_back(text);
  }
  void step(const engine::RealtimeLoop& loop) {
    if (!loop.state().parted.empty()) return;  // the pieces are no longer one curve
    pairs.clear();
    for (const auto& c : loop.simulator().contacts()) pairs.emplace_back(c.link_a, c.link_b);
    const std::array<int, 2> grasps = {loop.held_node(0), loop.held_node(1)};
    pad_contacts(loop);
    try {
      tracker.update(loop.time(), loop.state().position, pairs);
      sequence.observe(tracker, grasps, pad_nodes);
      stepped = true;
    } catch (const InputError& e) {  // a state the tracker cannot read: start again next tick
      note("at " + std::to_string(loop.time()) + " s the tracker restarted: " + e.what());
      tracker.reset();
      stepped = false;
    }
  }
  // Whether a throw was laid down since the last call whose sense is opposite to the throw's before
  // it (the latest not undone): a square throw, which the guided hands feel as a double tap.
  std::size_t events_seen = 0;
  bool laid_square() {
    const auto& events = sequence.events();
    const auto& throws = sequence.throws();
    bool square = false;
    for (; events_seen < events.size(); ++events_seen) {
      const topology::ThrowEvent& e = events[events_seen];
      if (e.kind != topology::ThrowEventKind::laid_down) continue;
      for (int k = e.throw_index - 1; k >= 0; --k) {
        const topology::TrackedThrow& before = throws[static_cast<std::size_t>(k)];
        if (before.undone) continue;
        square = square || before.sense != e.state.sense;
        break;
      }
    }
    return square;
  }
  void check(double time, const topology::KnotReport& reference) {
    if (!stepped || reference.type == KnotType::kTooComplex) return;
    ++out->tracker_checks;
    if (tracker.knot().type == reference.type) return;
    ++out->tracker_disagreements;
    note("at " + std::to_string(time) + " s the tracker had " + std::string(to_string(tracker.knot().type)) + ", the classifier " +
         std::string(to_string(reference.type)));
    tracker.adopt(reference);
  }
  // The attempt ended: the last throw's fate, then the scored throws from the tracked ones and
  // the classifier's (`reference`).
  void finish(const std::vector<topology::Throw>& reference) {
    if (stepped) sequence.finish(tracker);
    out->tracked_events = sequence.events();
    std::string disagreement;
    out->throws = topology::scored_throws(reference, sequence.throws(), &disagreement);
    if (!disagreement.empty()) note(disagreement);
  }
};

// What the error counts need beside the loop's own samples (issue 22.3), read from the loop's
// state only, so the physics runs as without it: the distance from each instrument's jaws to the
// thread or needle (for missed grasps), the gap between the two instruments' bodies (collisions),
// and the needle's direction where it crossed the tissue at each puncture (entry and exit angles).
struct ErrorProbe {
  std::vector<assess::PunctureGeometry> punctures;  // one per environment puncture, in its order
  std::vector<Vec3> needle;                         // the needle's polyline this tick, reused

  static double segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
    const Vec3 ab = b - a;
    const double length2 = ab.squaredNorm();
    const double s = length2 > 0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
    return (a + s * ab - p).norm();
  }
  static double segments_distance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
    if ((b1 - b0).squaredNorm() == 0) return segment_distance(b0, a0, a1);  // a link or arc piece of no length
    return physics::forces::closest_points(a0, a1, b0, b1).distance;
  }
  // m from the jaws of instrument i (the segment from its tip a jaw length along its shaft) to the
  // nearest point of the thread or the needle.
  double object_distance(const engine::RealtimeLoop& loop, int i, const Vec3& direction, double jaw_length) const {
    const Vec3 hinge = loop.tip_world(i), end = hinge + jaw_length * direction;
    const physics::ThreadState& thread = loop.state();
    double best = std::numeric_limits<double>::infinity();
    for (int link = 0; link + 1 < static_cast<int>(thread.position.size()); ++link) {
      if (thread.intact(link)) best = std::min(best, segments_distance(hinge, end, thread.position[link], thread.position[link + 1]));
    }
    for (std::size_t k = 1; k < needle.size(); ++k) best = std::min(best, segments_distance(hinge, end, needle[k - 1], needle[k]));
    return best;
  }
  void step(const engine::RealtimeLoop& loop, assess::AttemptTrace& trace) {
    needle.clear();
    const physics::Environment* env = loop.environment();
    if (!env) return;
    if (env->instrument_count() >= 2 && loop.has_device(0) && loop.has_device(1)) {
      trace.instrument_gap.time.push_back(loop.time());
      trace.instrument_gap.gap.push_back(assess::instrument_gap(env->instrument(0), env->instrument(1)));
    }
    if (env->has_needle()) needle = env->needle_points();
    const auto& made = env->punctures();
    if (made.size() < punctures.size()) punctures.resize(made.size());  // a tick undone
    for (std::size_t k = punctures.size(); k < made.size(); ++k) {
      // The needle's direction along the piece of its arc nearest the puncture.
      Vec3 direction = Vec3::Zero();
      double nearest = std::numeric_limits<double>::infinity();
      for (std::size_t j = 1; j < needle.size(); ++j) {
        const double d = segment_distance(made[k].position, needle[j - 1], needle[j]);
        if (d < nearest) nearest = d, direction = (needle[j] - needle[j - 1]).normalized();
      }
      punctures.push_back({made[k].time, made[k].entry, arr(made[k].normal), arr(direction)});
    }
  }
  // The attempt's own punctures (the scene's stitch is made at time 0), with the needle's direction.
  void finish(assess::AttemptTrace& trace) const {
    for (const auto& p : punctures) {
      if (p.time > 0) trace.puncture_geometry.push_back(p);
    }
  }
};

}  // namespace

RecordingInfo recording_info(const std::string& recording_path) {
  const hw::Recording recording = hw::read_recording(recording_path);
  RecordingInfo info;
  for (const auto& i : recording.header.instruments) {
    info.instrument_names.push_back(i.name);
    info.instrument_kinds.push_back(i.kind);
  }
  std::string cue_record;
  for (const auto& e : recording.events) {
    if (e.kind != hw::EventKind::custom) continue;
    if (e.code == kSceneEvent) info.scene_path = e.text;
    if (e.code == kSceneHashEvent) info.scene_hash = e.text;
    if (e.code == kStateHashEvent) info.final_state_hash = parse_state_hash(e.text, recording_path);
    if (e.code == kInstrumentModelEvent) info.coupled_instruments = e.text == "coupled";
    if (e.code == kEndedEarlyEvent) info.ended_early = e.text;
    if (e.code == kEndReasonEvent) info.end_reason = e.text;
    if (e.code == kGuidanceEvent) info.guidance.gains = parse_guidance_text(e.text, recording_path);
    if (e.code == kCueGainsEvent) cue_record = e.text;
    if (e.code == kGuidanceReferenceEvent && e.instrument < info.guidance.reference.size()) {
      info.guidance.reference[e.instrument] = e.text;
    }
  }
  if (info.scene_path.empty()) {
    throw InputError(recording_path, "events", "names no scene (not a lapknot session recording); give --scene");
  }
  if (!cue_record.empty()) {
    const double rate = recording.header.tick_rate_hz;
    info.guidance.cues = parse_cue_text(cue_record, recording_path, std::isfinite(rate) && rate > 0 ? 1.0 / rate : 1e-3);
  }
  info.complete = !recording.truncated;
  info.valid_bytes = recording.valid_bytes;
  info.tick_records = recording.ticks.size();
  if (std::isfinite(recording.header.tick_rate_hz) && recording.header.tick_rate_hz > 0) {
    info.recorded_seconds = static_cast<double>(info.tick_records) / recording.header.tick_rate_hz;
  }
  return info;
}

std::string RecordingInfo::incomplete_reason() const {
  if (complete) return "";
  return "the recording is incomplete: it has no end record (cut short after " + std::to_string(tick_records) +
         " ticks, good data up to byte " + std::to_string(valid_bytes) + "), so the attempt did not finish recording";
}

SessionSpec replay_spec(const std::string& recording_path, const std::string& scene_override) {
  const RecordingInfo info = recording_info(recording_path);
  SessionSpec spec;
  spec.scene_path = scene_override.empty() ? info.scene_path : scene_override;
  spec.loop.couple_instruments = info.coupled_instruments;
  spec.guidance = info.guidance;
  spec.recorded_end = info.ended_early;
  spec.recorded_end_reason = info.end_reason;
  for (std::size_t i = 0; i < info.instrument_names.size() && i < spec.devices.size(); ++i) {
    // An instrument that had no device (kind "none": a one-handed session) stays out of the way as it
    // did live; replaying its empty stream would put it at a default pose, in the scene's tissue
    // (the needle pass blew up at its first tick and replayed DIFFERS).
    const bool had_device = i >= info.instrument_kinds.size() || info.instrument_kinds[i] != "none";
    if (info.instrument_names[i] != "none" && had_device) spec.devices[i] = "replay:" + recording_path + "#" + info.instrument_names[i];
  }
  // A replay runs the recorded ticks, no more: one with no devices to replay (instruments named
  // "none") would otherwise run the default 600 s (issue 28.9), and a session the clock ended
  // (--duration, an exercise's cutoff) would run on with its devices holding their last pose and
  // end in another state.
  if (info.recorded_seconds) spec.max_duration = std::min(spec.max_duration, *info.recorded_seconds);
  return spec;
}

std::string SessionGoal::describe() const {
  char text[160];
  std::string what;
  if (knot) what = std::string(to_string(*knot)) + " knot tied, both instruments off the thread";
  if (needle_transfers > 0) {
    std::snprintf(text, sizeof text, "needle handed over %d time%s, held by %s alone", needle_transfers,
                  needle_transfers == 1 ? "" : "s", needle_holder == 0 ? "the left" : needle_holder == 1 ? "the right" : "one instrument");
    what += (what.empty() ? "" : "; ") + std::string(text);
  }
  std::snprintf(text, sizeof text, " for %.1f s", settle_s);
  return what + text;
}

SessionGoal exercise_goal(const curriculum::Exercise& exercise) {
  SessionGoal goal;
  goal.knot = exercise.required_knot;
  for (const assess::Criterion& c : exercise.rubric.criteria) {
    const bool at_least = c.op == assess::CompareOp::greater_equal || c.op == assess::CompareOp::equal;
    if (c.metric == "needle.transfers" && at_least) goal.needle_transfers = static_cast<int>(std::ceil(c.threshold));
    if (c.metric == "needle.transfers" && c.op == assess::CompareOp::greater) goal.needle_transfers = static_cast<int>(std::floor(c.threshold)) + 1;
    if ((c.metric == "left.holds_needle_at_end" || c.metric == "right.holds_needle_at_end") && c.op == assess::CompareOp::equal &&
        c.threshold == 1) {
      goal.needle_holder = c.metric[0] == 'l' ? 0 : 1;
    }
  }
  // A holder alone is no goal: the needle starts in a jaw.
  if (goal.needle_transfers <= 0) goal.needle_holder = -1;
  return goal;
}

void GoalWatch::observe_tick(double t, const std::array<bool, 2>& holds_thread, const std::array<bool, 2>& holds_needle) {
  if (met_) return;
  const bool free = !holds_thread[0] && !holds_thread[1];
  if (!free) free_since_ = -1;
  else if (free_since_ < 0) free_since_ = t;
  // A hand-off: the needle held by one instrument alone after the other held it alone (held by
  // both in between, as a hand-off is made, or dropped and picked up by the other).
  const int alone = holds_needle[0] == holds_needle[1] ? -1 : (holds_needle[0] ? 0 : 1);
  if (alone < 0) {
    held_alone_since_ = -1;
  } else {
    if (holder_ >= 0 && alone != holder_) ++transfers_;
    if (alone != holder_ || held_alone_since_ < 0) held_alone_since_ = t;
    holder_ = alone;
  }
  bool knot_done = true, needle_done = true;
  if (goal_.knot) knot_done = free_since_ >= 0 && knot_since_ >= 0 && t - std::max(free_since_, knot_since_) >= goal_.settle_s;
  if (goal_.needle_transfers > 0) {
    needle_done = transfers_ >= goal_.needle_transfers && held_alone_since_ >= 0 &&
                  (goal_.needle_holder < 0 || holder_ == goal_.needle_holder) && t - held_alone_since_ >= goal_.settle_s;
  }
  met_ = goal_.active() && knot_done && needle_done;
}

void GoalWatch::observe_knot(double t, KnotType type) {
  if (type != goal_.knot) knot_since_ = -1;
  else if (knot_since_ < 0) knot_since_ = t;
}

namespace {

// The devices of a session, one per instrument: made from their specs and opened, or the
// caller's (nullptr: none).
struct SessionDevices {
  std::vector<std::unique_ptr<hw::InstrumentDevice>> owned;
  std::vector<hw::InstrumentDevice*> used;
};

constexpr std::array<const char*, 2> kInstrumentNames = {"left", "right"};

SessionDevices open_devices(const SessionSpec& spec) {
  SessionDevices devices;
  for (int i = 0; i < 2; ++i) {
    if (spec.devices[i].empty()) {
      devices.used.push_back(spec.device_objects[i]);
      continue;
    }
    devices.owned.push_back(hw::make_device(spec.devices[i], std::string("--") + kInstrumentNames[i], kInstrumentNames[i]));
    devices.owned.back()->open();
    devices.used.push_back(devices.owned.back().get());
  }
  return devices;
}

// The virtual trainee's planned path, tied once for both hands: the last plan's spec and paths.
struct PlannedPaths {
  std::string spec;
  std::array<std::shared_ptr<const hw::ReferencePath>, 2> paths;
};

// Instrument i's guidance reference: a plan (planned:PLAN), a trajectory or a recording.
std::shared_ptr<const hw::ReferencePath> reference_path_for(const SessionSpec& spec, int i, PlannedPaths& planned) {
  const std::string& reference = spec.guidance.reference[i];
  const char* name = kInstrumentNames[i];
  if (reference.size() > hw::kMaxEventText) {
    throw InputError("guidance", std::string("reference.") + name, "longer than 255 bytes (the recording keeps the spec)");
  }
  if (reference.rfind(kPlannedReference, 0) == 0) {
    if (reference != planned.spec) {
      const ThrowPlan plan = parse_throw_plan(reference.substr(kPlannedReference.size()), std::string("guidance reference.") + name);
      planned.paths = planned_reference(spec.scene_path, plan, spec.loop.tick);
      planned.spec = reference;
    }
    return planned.paths[static_cast<std::size_t>(i)];
  }
  if (reference.rfind("scripted:", 0) != 0 && reference.rfind("replay:", 0) != 0) {
    throw InputError("guidance", std::string("reference.") + name,
                     "'" + reference + "': a reference is a trajectory, a recording or the virtual trainee's plan "
                     "(scripted:PATH, replay:PATH#STREAM, planned:PLAN)");
  }
  const auto device = hw::make_device(reference, std::string("guidance reference (") + name + ")", name);
  device->open();
  // The whole reference, not cut at this session's length: a replay (which runs only the
  // recorded ticks) then looks ahead along the same path as the live run did.
  return std::make_shared<const hw::ReferencePath>(hw::reference_from_device(*device, spec.loop.tick, kMaxReferenceSeconds, reference));
}

// The spec's loop options, with its guidance (checked) and each hand's reference path.
engine::LoopOptions session_loop_options(const SessionSpec& spec) {
  engine::LoopOptions loop_options = spec.loop;
  if (!spec.guidance.active()) return loop_options;
  hw::validate_guidance_gains(spec.guidance.gains, "guidance", "guidance.");
  hw::validate_cue_gains(spec.guidance.cues, spec.loop.tick, "guidance", "guidance.cues.");
  loop_options.guidance = spec.guidance.gains;
  loop_options.cues = spec.guidance.cues;
  loop_options.guidance_paths.resize(2);
  PlannedPaths planned;
  for (int i = 0; i < 2; ++i) {
    if (!spec.guidance.reference[i].empty()) loop_options.guidance_paths[i] = reference_path_for(spec, i, planned);
  }
  return loop_options;
}

// The recording's writer (null without a record path): the scene's hash, the program, the tick
// rate, the start, and each instrument's device kind and limits.
std::unique_ptr<hw::RecordingWriter> start_recording(const SessionSpec& spec, const std::string& scene_text,
                                                     const std::vector<hw::InstrumentDevice*>& devices) {
  if (spec.record_path.empty()) return nullptr;
  hw::RecordingHeader header;
  header.scene_hash = fnv1a64(scene_text);
  header.program_version = LAPKNOT_PROGRAM_VERSION;
  header.tick_rate_hz = 1.0 / spec.loop.tick;
  header.start_time_unix_s = static_cast<double>(std::time(nullptr));
  for (int i = 0; i < 2; ++i) {
    header.instruments.push_back({kInstrumentNames[i], devices[i] ? std::string(devices[i]->kind()) : std::string("none"),
                                  devices[i] ? devices[i]->limits() : hw::DeviceLimits{}});
  }
  hw::RecordingWriterConfig record_config;
  record_config.signing_key = spec.recording_key;
  return std::make_unique<hw::RecordingWriter>(spec.record_path, header, record_config);
}

// What a replay needs to run the session again as it ran: the scene, its hash, the instrument
// model, and the guidance (its gains, the cues' and each hand's reference).
void add_session_events(const SessionSpec& spec, const std::string& scene_hash, engine::RealtimeLoop& loop) {
  loop.add_event(hw::EventKind::custom, -1, kSceneEvent, spec.scene_path);
  loop.add_event(hw::EventKind::custom, -1, kSceneHashEvent, scene_hash);
  loop.add_event(hw::EventKind::custom, -1, kInstrumentModelEvent, spec.loop.couple_instruments ? "coupled" : "rigid");
  if (!spec.guidance.active()) return;
  loop.add_event(hw::EventKind::custom, -1, kGuidanceEvent, guidance_text(spec.guidance.gains));
  loop.add_event(hw::EventKind::custom, -1, kCueGainsEvent, cue_text(spec.guidance.cues));
  for (int i = 0; i < 2; ++i) {
    if (!spec.guidance.reference[i].empty()) loop.add_event(hw::EventKind::custom, i, kGuidanceReferenceEvent, spec.guidance.reference[i]);
  }
}

// A session while it runs and as it ends: what watches the loop (the knot trackers, the error
// probe, the goal, the person's ending; each only reads the loop, so the physics runs as without
// them) and what they fill in the result (the trace, the frames, the knot, the events).
class SessionRun {
 public:
  SessionRun(const SessionSpec& spec, SessionResult& result, engine::RealtimeLoop& loop);
  // Ticks until the duration, the loop's own end, the goal, the trainee or the caller's stop.
  void run();
  // However the session ended: the force to zero, the ending recorded, the result filled.
  void end(hw::RecordingWriter* recorder);

 private:
  void observe_tick();
  void sample_instruments(double t);
  void sample_tissue(double t);
  void keep_frame(double t);
  void hud_snapshot(engine::Snapshot& s);
  void record_how_it_ended();
  void record_final_state();
  std::string record_why_it_ended();
  void fill_loop_results(const std::string& stopped);
  void trace_tissue();
  void read_knot();
  void trace_events();

  const SessionSpec& spec_;
  SessionResult& result_;
  assess::AttemptTrace& trace_;
  engine::RealtimeLoop& loop_;
  topology::ThrowTracker tracker_;
  TrackedKnot tracked_;
  ErrorProbe errors_;
  std::array<double, 2> jaw_length_;
  std::uint64_t frame_every_, max_ticks_, snapshot_every_;
  // The snapshots for a viewer are the session's (not the loop's own publishing), so that they carry
  // the HUD's fields: the throws so far and what the caller adds (on_snapshot). Read-only.
  engine::Snapshot live_;  // reused: its vectors keep their capacity
  PersonEnding person_;  // checked at each tick boundary, never within a tick
  GoalWatch goal_;
  engine::WallClockPacer pacer_;  // started last: the session's wall clock
};

SessionRun::SessionRun(const SessionSpec& spec, SessionResult& result, engine::RealtimeLoop& loop)
    : spec_(spec),
      result_(result),
      trace_(result.trace),
      loop_(loop),
      jaw_length_{spec.loop.grasp.jaw_length, spec.loop.grasp.jaw_length},
      frame_every_(std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(spec.frame_interval / spec.loop.tick)))),
      max_ticks_(static_cast<std::uint64_t>(std::llround(spec.max_duration / spec.loop.tick))),
      snapshot_every_(static_cast<std::uint64_t>(std::max(1, spec.loop.snapshot_every))),
      goal_(spec.goal) {
  tracked_.out = &result.knot;
  tracked_.pad_reach = result.scene.model.diameter;
  trace_.thread_breaking_load = result.scene.model.breaking_load;
  if (const physics::Environment* env = loop.environment()) {
    for (int i = 0; i < std::min(2, env->instrument_count()); ++i) {
      jaw_length_[i] = env->instrument(i).geometry().jaw_length;
    }
  }
}

void SessionRun::run() {
  while (loop_.tick_count() < max_ticks_ && !(spec_.stop && spec_.stop->load())) {
    if (person_.poll(spec_)) break;
    const bool more = loop_.tick();
    observe_tick();
    if (spec_.paced) pacer_.wait_until(loop_.time());
    if (!more || goal_.met() || person_.ended()) break;
  }
}

void SessionRun::observe_tick() {
  tracked_.step(loop_);
  if (tracked_.laid_square()) loop_.cue_square_throw();
  if (spec_.on_tick) spec_.on_tick(loop_);
  if (spec_.end_on_button) person_.read_buttons(loop_);
  if (spec_.snapshots && (loop_.tick_count() - 1) % snapshot_every_ == 0) {
    hud_snapshot(live_);
    spec_.snapshots->publish(live_);
  }
  const double t = loop_.time();
  errors_.step(loop_, trace_);
  sample_instruments(t);
  sample_tissue(t);
  if (loop_.tick_count() % frame_every_ == 0) keep_frame(t);
  if (spec_.goal.active()) {
    goal_.observe_tick(t, {loop_.held_node(0) >= 0, loop_.held_node(1) >= 0}, {loop_.holds_needle(0), loop_.holds_needle(1)});
  }
}

void SessionRun::sample_instruments(double t) {
  for (int i = 0; i < 2; ++i) {
    if (!loop_.has_device(i)) continue;
    const hw::DeviceSample& s = loop_.sample(i);
    assess::InstrumentSample sample;
    sample.time = t;
    sample.tip_position = arr(loop_.tip_world(i));
    const Vec3 direction_world = loop_.mount(i).R_world_D * s.direction_D;
    sample.trocar_direction = arr(direction_world);
    sample.insertion_depth = s.insertion_depth_m;
    sample.roll = s.roll_rad;
    sample.jaw_opening = s.jaw_opening;
    sample.thread_force = arr(-loop_.thread_force(i));  // force on the thread at the grasp
    sample.grasping = loop_.held_node(i) >= 0 || loop_.holds_needle(i);  // the thread, or the needle on it
    sample.object_distance = errors_.object_distance(loop_, i, direction_world, jaw_length_[i]);
    trace_.instruments[i].push_back(sample);
  }
}

void SessionRun::sample_tissue(double t) {
  if (const physics::Environment* env = loop_.environment(); env && env->definition().pad) {
    const Vec3 pull = env->pad().pull;
    trace_.tissue.time.push_back(t);
    trace_.tissue.force.push_back(arr(pull));
  }
}

void SessionRun::keep_frame(double t) {
  engine::Frame f;
  f.t = t;
  f.points = loop_.state().position;
  for (const auto& c : loop_.simulator().contacts()) f.contacts.push_back({c.link_a, c.link_b});
  // Throws are tracked on the whole suture; after a tear the attempt has failed, and the
  // pieces' ends are no longer one curve (the final knot is read piece by piece).
  if (loop_.state().parted.empty()) {
    tracker_.add_frame(t, f.points, contact_pairs(loop_.simulator()));
    tracked_.check(t, tracker_.last_frame());
    goal_.observe_knot(t, tracker_.last_frame().type);
  } else {
    goal_.observe_knot(t, KnotType::kUnknot);
  }
  result_.frames.push_back(std::move(f));
  if (spec_.keep_snapshots) {
    engine::Snapshot s;
    hud_snapshot(s);
    result_.snapshots.push_back(std::move(s));
  }
}

void SessionRun::hud_snapshot(engine::Snapshot& s) {
  loop_.fill_snapshot(s);
  s.exercise = spec_.exercise;
  s.knot_summary = tracker_.summary();
  // The HUD's current throw, from the crossing tracker (issue 23.5).
  if (const std::string now = tracked_.sequence.current_text(); !now.empty()) s.knot_summary += "; now " + now;
  if (spec_.on_snapshot) spec_.on_snapshot(s, loop_, tracker_.throws().size());
}

void SessionRun::end(hw::RecordingWriter* recorder) {
  // However the session ended, the hands are left with no force on them (the fault ramp, off the
  // recording: a replay is unchanged by it).
  loop_.ramp_force_down(spec_.paced);
  record_how_it_ended();
  record_final_state();
  const std::string stopped = record_why_it_ended();
  if (recorder) recorder->close();
  loop_.finish(pacer_.elapsed());
  fill_loop_results(stopped);
  trace_tissue();
  read_knot();
  trace_events();
}

void SessionRun::record_how_it_ended() {
  if (person_.ended()) {
    char text[128];
    std::snprintf(text, sizeof text, "ended by the trainee (%s) at %.3f s", person_.how().c_str(), loop_.time());
    result_.ended_early = text;
    loop_.add_event(hw::EventKind::custom, -1, kEndedEarlyEvent, text);
  } else {
    result_.ended_early = spec_.recorded_end;
  }
  if (goal_.met()) {
    char at[48];
    std::snprintf(at, sizeof at, " (met at %.3f s)", loop_.time());
    result_.goal_text = spec_.goal.describe() + at;
  }
}

void SessionRun::record_final_state() {
  result_.final_state = loop_.state();
  result_.state_hash = loop_.state_hash();
  char hex[32];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(result_.state_hash));
  loop_.add_event(hw::EventKind::custom, -1, kStateHashEvent, hex);
}

std::string SessionRun::record_why_it_ended() {
  // Why it ended, recorded so that a replay (which ends at the recorded tick count) can say.
  std::string stopped = loop_.stats().stopped_because;  // the loop's own: "devices ended", "fault limit", ...
  if (person_.ended()) stopped = person_.reason();
  if (goal_.met()) stopped = "goal met";
  if (stopped.empty()) stopped = loop_.tick_count() >= max_ticks_ ? "duration" : "ended";
  result_.end_reason = spec_.recorded_end_reason.empty() ? stopped : spec_.recorded_end_reason;
  loop_.add_event(hw::EventKind::custom, -1, kEndReasonEvent, result_.end_reason);
  return stopped;
}

void SessionRun::fill_loop_results(const std::string& stopped) {
  result_.stats = loop_.stats();
  result_.stats.stopped_because = stopped;
  result_.events = loop_.events();
  result_.tick = spec_.loop.tick;
  result_.guided = spec_.guidance.active();
  result_.guidance_level = result_.guided ? spec_.guidance.gains.level : 0.0;
  for (int i = 0; i < 2; ++i) result_.guidance[i] = loop_.guidance(i).stats();
}

void SessionRun::trace_tissue() {
  // Where the needle went through the tissue, and where it should have.
  const physics::Environment* env = loop_.environment();
  if (!env) return;
  // Only the attempt's own punctures: the scene's pre-made stitch (time 0) is not the trainee's.
  for (const auto& p : env->punctures()) {
    if (p.time > 0) trace_.puncture_positions.push_back(arr(p.position));
  }
  if (env->definition().pad) {
    for (const auto& m : env->definition().pad->marks) trace_.target_marks.push_back(arr(m));
  }
  errors_.finish(trace_);
  // The gap the stitch leaves in the slit as the attempt ends.
  if (env->pad().slit_gap >= 0) trace_.slit_gap = env->pad().slit_gap;
}

void SessionRun::read_knot() {
  // The knot as tied.
  KnotOutcome& knot = result_.knot;
  knot.final = classify_pieces(result_.final_state, contact_pairs(loop_.simulator()));
  tracked_.finish(tracker_.throws());
  knot.summary = tracker_.summary();
  if (knot.final.type != KnotType::kUnknot && knot.final.type != KnotType::kTooComplex) {
    knot.complete_time = knot.throws.empty() ? loop_.time() : knot.throws.back().time;
  }
  trace_.knot_type = knot.final.type;
  for (const auto& th : knot.throws) trace_.throws.push_back({th.wraps, th.sense});
}

void SessionRun::trace_events() {
  // Events for the assessment, in time order.
  for (const engine::LoopEvent& e : result_.events) {
    if (e.kind == hw::EventKind::custom) continue;
    assess::Event a;
    a.time = e.t;
    a.kind = to_assess(e.kind);
    a.instrument = e.instrument;
    if (e.instrument >= 0 && e.instrument < 2 && !trace_.instruments[e.instrument].time.empty()) {
      // nearest sample's tip position
      const auto& track = trace_.instruments[e.instrument];
      std::size_t k = std::min(track.size() - 1, static_cast<std::size_t>(std::max(0.0, e.t / spec_.loop.tick)));
      a.position = track.tip_position[k];
    }
    a.detail = e.text;
    if (e.kind == hw::EventKind::grasp || e.kind == hw::EventKind::release) {
      a.object = e.needle ? assess::GraspedObject::needle : assess::GraspedObject::thread;
    }
    a.premade = e.premade;
    trace_.events.push_back(a);
  }
  if (result_.knot.complete_time >= 0) {
    assess::Event done;
    done.time = result_.knot.complete_time;
    done.kind = assess::EventKind::knot_complete;
    done.detail = to_string(result_.knot.final.type);
    trace_.events.push_back(done);
  }
  std::stable_sort(trace_.events.begin(), trace_.events.end(), [](const assess::Event& a, const assess::Event& b) { return a.time < b.time; });
}

}  // namespace

SessionResult run_session(const SessionSpec& spec) {
  SessionResult result;
  const std::string scene_text = read_file(spec.scene_path);
  result.scene = engine::load_scene(spec.scene_path);
  result.scene_hash = content_hash(scene_text);
  const engine::Scene& scene = result.scene;
  const SessionDevices devices = open_devices(spec);
  const engine::LoopOptions loop_options = session_loop_options(spec);
  engine::RealtimeLoop loop(scene, engine::scene_mounts(scene), devices.used, loop_options);
  if (spec.on_substep) loop.set_substep_observer(spec.on_substep);
  const std::unique_ptr<hw::RecordingWriter> recorder = start_recording(spec, scene_text, devices.used);
  if (recorder) loop.attach_recorder(recorder.get());
  add_session_events(spec, result.scene_hash, loop);
  SessionRun session(spec, result, loop);
  session.run();
  session.end(recorder.get());
  return result;
}

}  // namespace lapknot::training
