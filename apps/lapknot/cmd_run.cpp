// lapknot run / lapknot replay: a session with instrument devices through the real-time loop.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>

#include "command.hpp"
#include "db_cli.hpp"
#include "session_cli.hpp"
#include "training_cli.hpp"
#include "pictures.hpp"
#include "lapknot/training/attempt.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/training/session.hpp"
#include "lapknot/training/tying.hpp"
#include "lapknot/viewer/camera.hpp"
#include "lapknot/viewer/input.hpp"
#include "lapknot/viewer/offscreen.hpp"
#include "lapknot/viewer/window.hpp"

#include <atomic>
#include <chrono>
#include <optional>
#include <mutex>
#include <thread>

namespace lapknot::cli::run_command {
namespace {

void print_session(const training::SessionResult& r) {
  const auto& s = r.stats;
  std::cout << r.scene.name << ": " << s.ticks << " ticks (" << s.physics_steps << " physics steps) in "
            << s.wall_seconds << " s wall; tick time median " << s.tick_times.median * 1e6 << " us, p99 "
            << s.tick_times.p99 * 1e6 << " us, max " << s.tick_times.max * 1e6 << " us; " << s.overruns
            << " overruns, " << s.physics_faults << " physics faults, " << s.device_faults << " device faults; stopped: "
            << s.stopped_because << "\n";
  for (const auto& e : r.events) {
    // Session bookkeeping is left out; what a device said (a tracker's STATUS text) is shown.
    if (e.kind == hw::EventKind::custom && e.code != hw::kDeviceMessageEvent) continue;
    std::cout << "  t = " << e.t << " s: " << hw::to_string(e.kind) << (e.instrument >= 0 ? (e.instrument == 0 ? " (left)" : " (right)") : "")
              << ": " << e.text << "\n";
  }
  std::cout << "knot: " << r.knot.final.type;
  if (!r.knot.summary.empty()) std::cout << " (" << r.knot.summary << ")";
  char hex[32];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(r.state_hash));
  std::cout << "\nfinal state hash " << hex << "\n";
  if (!r.ended_early.empty()) std::cout << "the session was " << r.ended_early << "\n";
  std::cout << "session ended: " << r.end_reason << (r.goal_text.empty() ? "" : ": ") << r.goal_text << "\n";
  if (r.guided) {
    const auto& g = r.guidance;
    std::printf("guidance: level %.2f, on %.1f s, mean cue %.2f N, deviation from the reference mean %.1f mm, max %.1f mm\n",
                r.guidance_level, static_cast<double>(std::max(g[0].guided_ticks, g[1].guided_ticks)) * r.tick,
                std::max(g[0].mean_force_N(), g[1].mean_force_N()), 1e3 * std::max(g[0].mean_deviation_m(), g[1].mean_deviation_m()),
                1e3 * std::max(g[0].deviation_max_m, g[1].deviation_max_m));
  }
}

void print_policy(const training::TyingPolicy& policy, const training::SessionResult& r) {
  const auto& log = policy.log();
  std::cout << "virtual trainee: " << policy.skill().name << ", plan " << policy.plan().text << " (" << policy.plan().knot
            << "): tied " << r.knot.final.type << (r.knot.final.type == policy.plan().knot ? ", as planned" : ", NOT as planned")
            << "; errors: " << log.describe() << "; peak force felt " << log.peak_felt_N << " N\n";
  for (const auto& p : log.phases) std::cout << "  " << p << "\n";
}

void write_frames(const training::SessionResult& r, const std::string& out) {
  if (out.empty()) return;
  engine::RunResult run;
  run.frames = r.frames;
  run.stats.steps = static_cast<long>(r.stats.physics_steps);
  run.stats.wall_seconds = r.stats.wall_seconds;
  std::ofstream file(out);
  if (!file) throw InputError(out, "", "cannot write the result file");
  file << engine::to_json(run, r.scene).dump() << "\n";
}

// The attempt's score under --exercise, with its reasons.
void print_score(const assess::ScoreResult& score) {
  std::printf("score %.1f / 100, %s\n", score.score, score.passed ? "PASSED" : "not passed");
  for (const auto& reason : score.reasons) std::printf("  - %s\n", reason.c_str());
}

// The keyboard and mouse as instruments (lapknot run --view without devices): the window thread
// updates the input each frame and hands its samples over under a lock; the loop reads them here.
struct KeyboardHandoff {
  std::mutex lock;
  std::array<hw::DeviceSample, 2> samples;
};

class KeyboardDevice final : public hw::InstrumentDevice {
 public:
  KeyboardDevice(KeyboardHandoff& handoff, int instrument) : handoff_(handoff), instrument_(instrument) {}
  void open() override {}
  hw::ReadStatus read(double t, hw::DeviceSample& sample) override {
    std::lock_guard<std::mutex> guard(handoff_.lock);
    sample = handoff_.samples[instrument_];
    sample.timestamp_s = t;
    return hw::ReadStatus::ok;
  }
  void write(const hw::ForceCommand&) override {}
  std::string_view kind() const override { return "keyboard"; }
  const hw::DeviceLimits& limits() const override { return limits_; }
  void close() override {}

 private:
  KeyboardHandoff& handoff_;
  int instrument_;
  hw::DeviceLimits limits_;
};

// After a live session under an exercise: its end (score, reasons, why it ended) until the trainee
// leaves with an end key, closes the window or sends a signal. An end key still held from ending the session must
// be let go first, so the score is not skipped.
void show_until_left(viewer::ViewerWindow& window, viewer::ScopeControls& scope, const engine::Snapshot& shown,
                     const std::atomic<int>* stop_signal) {
  bool armed = false;
  auto previous = std::chrono::steady_clock::now();
  while (!window.close_requested() && !(stop_signal && stop_signal->load() != 0)) {
    window.poll();
    const bool pressed = viewer::end_key_pressed(window.keys());
    if (armed && pressed) break;
    armed = armed || !pressed;
    const auto now = std::chrono::steady_clock::now();
    scope.update(window.keys(), window.take_mouse(), std::chrono::duration<double>(now - previous).count(), false);
    previous = now;
    window.draw(shown, scope.camera());
    window.present();
  }
}

struct ViewedSession {
  training::SessionResult session;
  std::optional<assess::ScoreResult> score;  // under --exercise
};

// The session in a worker thread, paced to the wall clock, while this thread draws its snapshots
// with the live HUD (LiveHud: the exercise, its step, time against the target, force bars with the
// limit, the throws so far; at the end the score and its reasons). An end key (Escape, Enter) or
// closing the window ends the session as the trainee's. Without devices the keyboard and mouse
// drive both instruments (keys in docs/viewer.md).
ViewedSession run_with_view(training::SessionSpec spec, const curriculum::Exercise* exercise) {
  engine::SnapshotBuffer buffer;
  std::atomic<bool> done{false};
  std::atomic<int> end_request{0};
  spec.snapshots = &buffer;
  spec.paced = true;
  spec.end_request = &end_request;
  const engine::Scene scene = engine::load_scene(spec.scene_path);
  spec.on_snapshot = LiveHud(trainee_hud(exercise, &scene));
  std::unique_ptr<viewer::ViewerWindow> window;
  try {
    window = std::make_unique<viewer::ViewerWindow>();
  } catch (const viewer::DisplayUnavailable& e) {
    throw InputError("command line", "--view", std::string("no display to open a window on (") + e.what() + "); run without --view");
  }
  const bool keyboard = spec.devices[0].empty() && spec.devices[1].empty() && !spec.device_objects[0] && !spec.device_objects[1];
  KeyboardHandoff handoff;
  viewer::InstrumentKeyboardInput input;
  for (int i = 0; i < 2; ++i) handoff.samples[i] = input.sample(i);
  std::vector<std::unique_ptr<hw::InstrumentDevice>> keyboard_devices;
  if (keyboard) {
    for (int i = 0; i < 2; ++i) keyboard_devices.push_back(std::make_unique<KeyboardDevice>(handoff, i));
    spec.device_objects = {keyboard_devices[0].get(), keyboard_devices[1].get()};
  }
  ViewedSession out;
  std::exception_ptr failure;
  std::thread worker([&] {
    try {
      out.session = training::run_session(spec);
    } catch (...) {
      failure = std::current_exception();
    }
    done = true;
  });
  viewer::ScopeControls scope;  // placed behind the instrument ports by the first snapshot
  const viewer::ViewStats view = viewer::run_live_view(buffer, *window, scope, keyboard ? &input : nullptr,
                                                       [&] { return !done.load(); },
                                                       [&] {
                                                         std::lock_guard<std::mutex> guard(handoff.lock);
                                                         for (int i = 0; i < 2; ++i) handoff.samples[i] = input.sample(i);
                                                       });
  if (!done) end_request = static_cast<int>(view.end_key ? training::EndRequest::key : training::EndRequest::window_closed);
  worker.join();
  if (failure) std::rethrow_exception(failure);
  if (exercise) out.score = training::assess_session(out.session, *exercise).score;
  if (exercise && !view.window_closed) {
    engine::Snapshot last;
    buffer.latest(last);
    show_until_left(*window, scope, live_end_snapshot(std::move(last), out.session, out.score ? &*out.score : nullptr),
                    spec.stop_signal);
  }
  return out;
}

// `lapknot run`'s options beyond the session spec's (the exercise points into `course`, so the
// options are not moved).
struct RunOptions {
  std::string db_path;  // only for the key that signs --record
  std::string out, duration, tie, skill, seed, end_on_goal, guidance_reference;
  bool view = false;
  std::optional<curriculum::Curriculum> course;
  const curriculum::Exercise* exercise = nullptr;
};

// The command line into `spec` and `o`; with --exercise the scene may be left out: the exercise's own.
void take_run_options(Args& args, training::SessionSpec& spec, RunOptions& o) {
  spec.devices[0] = take_option(args, "--left");
  spec.devices[1] = take_option(args, "--right");
  spec.record_path = take_option(args, "--record");
  o.db_path = take_database_path(args);
  o.out = take_option(args, "--out");
  o.duration = take_option(args, "--duration", "600");
  spec.paced = take_flag(args, "--realtime");
  spec.loop.couple_instruments = take_flag(args, "--coupled");
  o.view = take_flag(args, "--view");
  o.tie = take_option(args, "--tie");
  o.skill = take_option(args, "--skill");
  o.seed = take_option(args, "--seed");
  const std::string exercise_id = take_option(args, "--exercise");
  o.end_on_goal = take_option(args, "--end-on-goal");
  o.guidance_reference = take_option(args, "--guidance-reference");
  if (!exercise_id.empty()) {
    o.course = load_curriculum_option(args);
    o.exercise = &exercise_option(*o.course, exercise_id);
  }
  if (o.exercise && args.empty()) args.push_back(o.exercise->scene_path.string());
  expect_positionals(args, 1, "one scene file");
}

// Something must move the instruments: devices, the virtual trainee (--tie, alone) or, with --view,
// the keyboard and mouse.
void check_drivers(const training::SessionSpec& spec, const RunOptions& o) {
  // --view paces the session itself.
  refuse_unpaced_live_devices(spec.devices, spec.paced || o.view);
  if (o.tie.empty() && (!o.skill.empty() || !o.seed.empty())) {
    throw InputError("command line", o.skill.empty() ? "--seed" : "--skill", "goes with --tie (the virtual trainee's plan)");
  }
  if (!o.tie.empty() && !(spec.devices[0].empty() && spec.devices[1].empty())) {
    throw InputError("command line", "--tie", "drives both instruments: give it without --left/--right");
  }
  if (spec.devices[0].empty() && spec.devices[1].empty() && !o.view && o.tie.empty()) {
    throw InputError("command line", "--left/--right",
                     "give at least one device (e.g. --right scripted:data/trajectories/circle.json), or --view to "
                     "drive the instruments with the keyboard and mouse");
  }
}

// Under --exercise: its title, and its goal when the session is to end on it.
void add_exercise(training::SessionSpec& spec, const RunOptions& o) {
  if (!o.exercise && o.end_on_goal == "yes") {
    throw InputError("command line", "--end-on-goal", "needs --exercise ID (the goal is the exercise's)");
  }
  if (o.exercise && parse_end_on_goal(o.end_on_goal, spec.devices)) spec.goal = training::exercise_goal(*o.exercise);
  if (o.exercise) spec.exercise = o.exercise->title;
}

// --tie: the virtual trainee's policy drives both instruments (attached to `spec`, which it must outlive).
std::unique_ptr<training::TyingPolicy> attach_tie(training::SessionSpec& spec, const RunOptions& o) {
  if (o.tie.empty()) return nullptr;
  const engine::Scene scene = engine::load_scene(spec.scene_path);
  auto policy = std::make_unique<training::TyingPolicy>(scene, training::parse_throw_plan(o.tie),
                                                        training::skill_profile(o.skill.empty() ? "expert" : o.skill),
                                                        parse_seed_option(o.seed));
  training::attach_policy(spec, *policy);
  return policy;
}

// The virtual trainee's planned path as the reference of both hands, the default gains at level
// 1 (docs/devices.md, "Guidance forces"): planned (the --tie plan, or the --exercise's knot) or
// planned:PLAN.
std::string planned_reference(const RunOptions& o) {
  const std::string& guidance_reference = o.guidance_reference;
  std::string plan_text;
  if (guidance_reference.rfind(training::kPlannedReference, 0) == 0) plan_text = guidance_reference.substr(training::kPlannedReference.size());
  else if (guidance_reference != "planned") {
    throw InputError("command line", "--guidance-reference", "'" + guidance_reference + "': allowed: planned or planned:PLAN");
  } else if (!o.tie.empty()) plan_text = o.tie;
  else if (o.exercise && o.exercise->required_knot) plan_text = training::plan_for_knot(o.exercise->required_knot, o.exercise->id);
  else throw InputError("command line", "--guidance-reference", "planned needs a plan: give --tie PLAN, --exercise ID or planned:PLAN");
  training::parse_throw_plan(plan_text, "--guidance-reference");  // refused here, before the planned tie is run
  return std::string(training::kPlannedReference) + plan_text;
}

int run(const Args& input) {
  Args args = input;
  training::SessionSpec spec;
  RunOptions o;
  take_run_options(args, spec, o);
  spec.max_duration = parse_session_duration(o.duration);
  check_drivers(spec, o);
  spec.scene_path = args[0];
  add_exercise(spec, o);
  const std::unique_ptr<training::TyingPolicy> policy = attach_tie(spec, o);
  if (!o.guidance_reference.empty()) {
    const std::string reference = planned_reference(o);
    spec.guidance.reference = {reference, reference};
  }
  std::optional<hw::RecordingKey> key;
  if (!spec.record_path.empty()) {
    key = hw::load_or_create_recording_key(training::recording_key_path(o.db_path));
    spec.recording_key = &*key;
  }
  const SessionSignals signals;
  spec.stop_signal = signals.flag();
  ViewedSession viewed = o.view ? run_with_view(spec, o.exercise) : ViewedSession{training::run_session(spec), std::nullopt};
  training::SessionResult& result = viewed.session;
  if (o.exercise && !viewed.score) viewed.score = training::assess_session(result, *o.exercise).score;
  print_session(result);
  if (policy) print_policy(*policy, result);
  if (viewed.score) print_score(*viewed.score);
  if (!spec.record_path.empty()) std::cout << "recording: " << spec.record_path << "\n";
  write_frames(result, o.out);
  return result.stats.stopped_because == "fault limit" ? kFailed : kOk;
}

int replay(const Args& input) {
  Args args = input;
  std::string scene = take_option(args, "--scene");
  const std::string out = take_option(args, "--out");
  const bool view = take_flag(args, "--view");
  expect_positionals(args, 1, "one recording file");
  const std::string path = args[0];
  const auto info = training::recording_info(path);
  training::SessionSpec spec = training::replay_spec(path, scene);
  spec.keep_snapshots = view;
  const auto result = training::run_session(spec);
  if (view) {
    // Pause, scrub and speed over the replayed frames (keys in docs/viewer.md).
    try {
      viewer::ViewerWindow window;
      std::vector<double> times;
      for (const auto& snapshot : result.snapshots) times.push_back(snapshot.t);
      viewer::ReplayControls controls(times);
      viewer::ScopeControls scope;  // placed behind the instrument ports by the first frame
      viewer::run_replay_view(result.snapshots, window, scope, controls);
    } catch (const viewer::DisplayUnavailable& e) {
      throw InputError("command line", "--view", std::string("no display to open a window on (") + e.what() + ")");
    }
  }
  if (!info.scene_hash.empty() && info.scene_hash != result.scene_hash) {
    std::cout << "warning: the scene file changed since the recording (" << info.scene_hash << " then, "
              << result.scene_hash << " now): the replay need not match\n";
  }
  print_session(result);
  if (!info.complete) {
    // Replayed as far as it goes, but there is no recorded end state to compare with.
    std::cerr << "warning: " << path << ": " << info.incomplete_reason() << "; replayed what it holds\n";
    write_frames(result, out);
    return kFailed;
  }
  if (info.final_state_hash) {
    const bool same = *info.final_state_hash == result.state_hash;
    std::cout << "replay " << (same ? "matches" : "DIFFERS FROM") << " the recorded final state bit for bit\n";
    write_frames(result, out);
    return same ? kOk : kFailed;
  }
  write_frames(result, out);
  return kOk;
}

const Registrar run_registrar({"run", "run a scene with instrument devices (real-time loop)",
                               "usage: lapknot run SCENE.json --left DEVICE --right DEVICE [--record FILE [--db PATH]] [--realtime]\n"
                               "                  [--coupled] [--duration S] [--out RESULT.json] [--view]\n"
                               "                  [--exercise ID [--curriculum FILE] [--end-on-goal yes|no]]\n"
                               "                  [--tie PLAN [--skill PROFILE] [--seed N]] [--guidance-reference planned[:PLAN]]\n\n"
                               "--guidance-reference planned: both hands are pulled towards the virtual trainee's planned path\n"
                               "(its plan tied with a steady hand, run first) with the default guidance gains at level 1; the plan\n"
                               "is --tie's, the --exercise's knot's, or PLAN (docs/devices.md, \"Guidance forces\"). The physics\n"
                               "is the same with it or without: only the force sent to the devices changes.\n"
                               "--record signs the recording with the installation's key: the --db's (PATH.key, default\n"
                               "lapknot.db.key), or $LAPKNOT_KEY; made at first use (docs/recording.md, \"Signatures\").\n"
                               "--exercise runs the session as that exercise (SCENE.json may then be left out: the exercise's):\n"
                               "its name, steps, target time and score on the --view HUD, its score printed at the end.\n"
                               "--end-on-goal: the session ends 0.5 s after the exercise's goal is met (its knot tied and both\n"
                               "instruments off the thread; the needle handed over as its rubric asks); default yes with a\n"
                               "live device, no otherwise (a scripted run ends as its script does).\n"
                               "--view opens a 3-D window (docs/viewer.md) and paces the session to the wall clock; with --view and\n"
                               "no devices, the keyboard and mouse drive both instruments.\n"
                               "DEVICE is scripted:PATH, replay:PATH[#left|#right], igtl:HOST:PORT[#NAME], igtl-listen:PORT[#NAME] or xitact:N (docs/devices.md).\n"
                               "--realtime paces the loop to the wall clock (1 kHz); otherwise it runs as fast as it can.\n"
                               "--coupled uses the coupled instrument model (docs/devices.md, \"Coupling\"; docs/robustness.md).\n"
                               "The session ends when every device's stream ends, after --duration (default 600 s), or on\n"
                               "SIGINT (Ctrl-C) or SIGTERM: the force is ramped to zero and the recording closed, and\n"
                               "`lapknot replay` reproduces it. A device's end button (bit 3: STRING end=1 over OpenIGTLink)\n"
                               "ends it as Ctrl-C does. A live device (igtl:, igtl-listen:, xitact:) needs --realtime (or --view).",
                               run});
const Registrar replay_registrar({"replay", "re-run a recorded session and check it reproduces bit for bit",
                                  "usage: lapknot replay RECORDING [--scene SCENE.json] [--out RESULT.json] [--view]\n\n"
                                  "--view then plays it in a window with pause, scrub and speed (docs/viewer.md).\n"
                                  "Replays every recorded device sample through the same loop and physics. Exit 0 when the\n"
                                  "final state matches the recorded one bit for bit, 1 when it differs or the recording is\n"
                                  "incomplete (cut short: no end record; replayed as far as it goes, with a warning).",
                                  replay});

}  // namespace
}  // namespace lapknot::cli::run_command
