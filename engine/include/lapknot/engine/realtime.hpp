#pragma once
// The real-time loop: devices in, physics, force out, one tick at a time (1 kHz by default).
//
//   read      each device's sample, checked by its SampleGuard (bad data: hold the last good pose)
//   grasp     a closing jaw takes the nearest thread node within reach; opening releases it
//   couple    a virtual coupling (spring-damper, physics/coupling.hpp) ties the simulated point to
//             the device's: each held node's proxy in a thread-only scene, each instrument's tip in
//             a scene with an environment. The loop stays passive however stiff the thread; the
//             hand feels the coupling spring, never the raw thread stiffness
//   step      the physics, as many steps as the scene's dt asks per tick (plus its own sub-steps)
//   force out the coupling force in the device frame, shaped by ForceOutput (clamped to the device
//             limits, rate-limited, ramped to zero on any fault), written to the device; with
//             guidance, the cue towards the reference path and the event cues (a detent at a
//             grasp of the thread, a buzz near its breaking load, a double tap when the caller
//             says a throw was laid square) are added before the shaping
//             (the hand feels them, the physics never sees them)
//   record    raw samples, statuses, the force sent and every event go to the recording
//   publish   every few ticks a Snapshot for readers (viewer, tracker), without locks
//
// A numerical fault in the physics is a status, not a crash: the physics restores its last good
// state, the force ramps to zero, the event is recorded and the loop goes on; after fault_limit
// faults in a row it stops cleanly. A recording that cannot be written (a full disk) is one
// event "recording stopped: <why>", a counter and zero force, and the session stops cleanly with
// what was written so far readable. Any exception from a step of a tick (a device, the physics, a
// writer) is handled the same way: the tick never throws; the failure is one event "tick failed:
// <why>", a counter, zero force and a clean end. A watchdog counts ticks that overrun their budget.
// Offline (batch) runs go as fast as they can; paced runs sleep to the wall clock (WallClockPacer).
//
// Determinism: a tick's inputs are the devices' samples at t = tick * dt (never the wall clock), so
// replaying a recording through the same build reproduces the physics bit for bit.
#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lapknot/engine/scene.hpp"
#include "lapknot/engine/snapshot.hpp"
#include "lapknot/physics/coupling.hpp"
#include "lapknot/hw/device.hpp"
#include "lapknot/hw/guard.hpp"
#include "lapknot/hw/cues.hpp"
#include "lapknot/hw/guidance.hpp"
#include "lapknot/hw/recording.hpp"

namespace lapknot::engine {

// Where an instrument's trocar sits in the scene: world = pivot + R_world_D * (point in D).
struct InstrumentMount {
  std::string name = "left";
  Vec3 pivot_world = Vec3(-0.08, 0, 0.12);
  Eigen::Matrix3d R_world_D = Eigen::Matrix3d::Identity();
};

// Virtual coupling (physics/coupling.hpp; docs/devices.md, "Coupling"). Two kinds of scene, two
// simulated points the hand is coupled to:
//   thread-only scenes: the held node's proxy (a point of 30 g), 300 N/m and 6 N s/m (about
//     critical): soft, because the proxy moves the node itself and a thread-only scene has
//     nothing else to stop the hand;
//   scenes with an environment: the instrument's tip (the whole instrument follows it about its
//     trocar; what it holds follows it rigidly), 50 g, 3000 N/m and 25 N s/m (critical: 2 sqrt(k
//     m) = 24.5). Stiff enough that the tip lags the hand by only F / k (1 mm at a 3 N pull), soft
//     enough for a grounded haptic device at 1 kHz ("a few hundred to a few thousand N/m",
//     ../shared/docs/domain.md section 7), and implicit, so stable with any thread stiffness.
using CouplingParams = physics::CouplingParams;
inline constexpr CouplingParams kNodeCoupling{300, 6, 0.03};
inline constexpr CouplingParams kInstrumentCoupling{3000, 25, 0.05};

struct GraspParams {
  double close_below = 0.2;   // jaw opening at which a grasp is attempted
  double open_above = 0.35;   // opening at which a held node is released (hysteresis)
  double reach = 3e-3;        // m: farthest a node may be from the jaws' centre to be taken
  double jaw_length = 15e-3;  // m: the jaws' centre is half of this beyond the tip
};

struct LoopOptions {
  double tick = 1e-3;          // s
  bool paced = false;          // sleep to the wall clock (a trainee session)
  double tick_budget = 1e-3;   // s: a tick taking longer is an overrun
  int overrun_limit = 20;      // overruns in a row that zero the force (paced runs)
  int fault_limit = 50;        // physics faults in a row that end the session
  int snapshot_every = 16;     // ticks between published snapshots
  CouplingParams coupling = kNodeCoupling;                   // thread-only scenes
  // Scenes with an environment: the coupled instrument model (each instrument's tip coupled to
  // the device's with instrument_coupling, and jaws that hold pinched thread,
  // physics::EnvironmentDefinition::jaws_hold_pinched_thread). Off: the instruments are posed
  // rigidly from the devices, as the bundled tie scripts were tuned (docs/robustness.md).
  bool couple_instruments = false;
  CouplingParams instrument_coupling = kInstrumentCoupling;
  GraspParams grasp;
  hw::SampleGuardConfig guard;
  hw::ForceOutputConfig force;
  // Guidance (hw/guidance.hpp, issue 31): per instrument, the reference path the hand is pulled
  // to (null or missing: none), with these gains. Added to the force the hand feels before it is
  // shaped; never to the physics.
  std::vector<std::shared_ptr<const hw::ReferencePath>> guidance_paths;
  hw::GuidanceGains guidance;
  // Event cues (hw/cues.hpp), for every instrument with guidance, scaled by its level: none
  // without guidance (`--guidance off`) or with cues.enabled false.
  hw::CueGains cues;
};

struct LoopEvent {
  std::uint64_t tick = 0;
  double t = 0;
  hw::EventKind kind = hw::EventKind::custom;
  int instrument = -1;
  std::uint32_t code = 0;
  std::string text;
  bool needle = false;   // grasp/release: of the needle (code is then 0), not of a thread node
  bool premade = false;  // puncture: of the scene's own stitch (made before the attempt, time 0)
};

struct TickTimes {
  double median = 0, p99 = 0, max = 0;  // s
};

struct LoopStats {
  std::uint64_t ticks = 0;
  std::uint64_t physics_steps = 0;
  std::uint64_t overruns = 0;
  std::uint64_t physics_faults = 0;
  std::uint64_t device_faults = 0;
  std::uint64_t recording_failures = 0;  // 0 or 1: the first failed write ends the session
  std::uint64_t tick_failures = 0;       // 0 or 1: a tick that threw ends the session
  double wall_seconds = 0;
  TickTimes tick_times;
  std::string stopped_because;  // "duration", "devices ended", "fault limit", "recording failed", "tick failed"
};

// The code of the fault event "recording stopped: <why>" (physics faults are 100 + status, the
// watchdog 200).
inline constexpr std::uint32_t kRecordingFailedFault = 300;
// The code of the fault event "tick failed: <why>" (an exception from a step of a tick).
inline constexpr std::uint32_t kTickFailedFault = 400;

// Pacing to the wall clock, one way for the loop's run(), its force ramp and a session
// (training/session.cpp): from its start, wait_until(s) sleeps until s seconds have passed.
class WallClockPacer {
 public:
  WallClockPacer() : start_(std::chrono::steady_clock::now()) {}
  void wait_until(double seconds) const;
  double elapsed() const;  // s since the start
 private:
  std::chrono::steady_clock::time_point start_;
};

class RealtimeLoop {
 public:
  // devices: one per mount (nullptr: no device, the instrument stays out of the way). The devices
  // must already be open. The scene's own controls (pins, keyframes) keep working beside grasps.
  RealtimeLoop(const Scene& scene, std::vector<InstrumentMount> mounts, std::vector<hw::InstrumentDevice*> devices,
               LoopOptions options = {});
  ~RealtimeLoop();

  void attach_recorder(hw::RecordingWriter* recorder) { recorder_ = recorder; }
  void attach_snapshots(SnapshotBuffer* buffer) { snapshots_ = buffer; }
  // Called after every accepted physics sub-step of every tick with the thread's state at its end
  // (physics::Simulator::set_substep_observer); read-only, so the physics is unchanged by it.
  // An empty function removes it.
  void set_substep_observer(physics::Simulator::SubstepObserver observer);

  // One tick. Returns false when the session is over (every device ended, the fault limit, a
  // failed recording or a failed tick). Never throws: a step that does is a failed tick.
  bool tick() noexcept;
  // Ticks until max_duration of simulated time or the session ends.
  const LoopStats& run(double max_duration);
  // For callers that tick themselves: fills the wall time and the tick-time distribution.
  void finish(double wall_seconds);
  // When the session is over: every device's force to zero through ForceOutput's fault ramp, a
  // tick at a time (to the wall clock when paced), without stepping the physics or recording, so
  // the recording and the state are what they were. Returns the ticks the ramp took.
  int ramp_force_down(bool paced);

  const physics::ThreadState& state() const;
  const physics::Simulator& simulator() const;
  std::uint64_t tick_count() const { return tick_; }
  double time() const { return static_cast<double>(tick_) * options_.tick; }
  double tick_length() const { return options_.tick; }  // s
  const std::vector<LoopEvent>& events() const { return events_; }
  const LoopStats& stats() const { return stats_; }
  // Per instrument this tick: world tip, held node (-1), force sent (device frame).
  Vec3 tip_world(int instrument) const;
  int held_node(int instrument) const;
  bool holds_needle(int instrument) const;  // the environment's needle is in its jaws
  const hw::ForceCommand& force_sent(int instrument) const;
  const hw::DeviceSample& sample(int instrument) const;  // after the guard
  const InstrumentMount& mount(int instrument) const;
  Vec3 thread_force(int instrument) const;  // force of the thread on the held node (0 if none)
  // The guidance cue this tick (device frame, before shaping; zero without guidance) and its
  // statistics (time under guidance, mean force, deviation from the reference).
  const hw::GuidanceField& guidance(int instrument) const;
  // The event cue this tick (device frame, before shaping; zero without guidance) and its counts.
  const hw::EventCues& cues(int instrument) const;
  // A throw was laid square (the caller's knot tracker says so, after a tick): every instrument
  // with guidance feels the square-throw double tap from the next tick (hw::EventCues). The loop
  // tracks no knots itself; the session does (training/session.cpp), so a replay taps alike.
  void cue_square_throw();
  // The most loaded intact link's tension over the suture's breaking load (0 without one), read
  // from the state after the step: what the tension warning compares with its lines.
  double tension_ratio() const;
  bool has_device(int instrument) const;
  // A session-level event (scene identity, outcome, ...), recorded like the loop's own.
  void add_event(hw::EventKind kind, int instrument, std::uint32_t code, std::string text) {
    emit(kind, instrument, code, std::move(text));
  }
  // The scene's environment (instruments, pad, needle, stitch), or null when it has none. With an
  // environment the instruments are posed in it from the devices, the environment grasps (thread
  // nodes between closing jaws, the needle between both jaw faces) and its contact force on each
  // instrument is what is fed back.
  const physics::Environment* environment() const { return environment_.get(); }
  // The current moment as a Snapshot (what publish() hands a viewer).
  void fill_snapshot(Snapshot& out) const;
  // FNV-1a over the bytes of every node's position, velocity, torsion and rate: equal states,
  // equal hashes (bit for bit).
  std::uint64_t state_hash() const;

 private:
  struct Instrument;
  void emit(hw::EventKind kind, int instrument, std::uint32_t code, std::string text);
  void record_tick();
  void recording_failed(const std::string& why);
  void tick_failed(const char* why) noexcept;
  // The steps of a tick, in order.
  bool read_devices();
  void read_device(Instrument& inst, int index, double t);
  void move_instrument(Instrument& inst, int index);
  void grasp_or_release(Instrument& inst, int index, const Eigen::Matrix3d& R_world_tool);
  void couple_held_node(Instrument& inst, const Eigen::Matrix3d& R_world_tool, const Vec3& tip_velocity);
  bool step_physics();
  std::size_t gather_controls(double at, double fraction);
  void physics_step_failed(const physics::StepReport& report);
  void physics_step_taken(std::size_t first_grasp);
  void hold_after_physics_fault();
  void send_force(bool physics_fault);
  void watch_tick_time(double elapsed);
  void publish_snapshot();

  const Scene& scene_;
  LoopOptions options_;
  std::unique_ptr<physics::Simulator> sim_;
  std::unique_ptr<physics::Environment> environment_;
  std::size_t punctures_seen_ = 0;
  bool avulsion_seen_ = false;
  void tick_environment_instruments();
  void add_guidance(Instrument& inst, bool fault, hw::ForceCommand& desired);
  void pose_environment_instrument(Instrument& inst, int index, const Vec3& tip_velocity);
  physics::ThreadState state_;
  std::vector<Instrument> instruments_;
  std::vector<physics::ControlNode> controls_;
  std::vector<physics::ControlNode> scene_controls_;
  std::vector<hw::DeviceSample> raw_samples_;
  std::vector<hw::ReadStatus> statuses_;
  std::vector<hw::ForceCommand> sent_;
  std::vector<LoopEvent> events_;
  std::vector<float> tick_seconds_;
  hw::RecordingWriter* recorder_ = nullptr;
  SnapshotBuffer* snapshots_ = nullptr;
  Snapshot snapshot_;
  std::uint64_t tick_ = 0;
  int fault_streak_ = 0;
  int overrun_streak_ = 0;
  bool over_ = false;
  LoopStats stats_;
};

// Default mounts of the two instruments for scenes that do not place them: trocars 16 cm apart,
// 12 cm above the work area, as in an FLS box trainer.
std::vector<InstrumentMount> default_mounts();
// The scene's own trocar pivots when its environment places instruments, else default_mounts().
std::vector<InstrumentMount> scene_mounts(const Scene& scene);

}  // namespace lapknot::engine
