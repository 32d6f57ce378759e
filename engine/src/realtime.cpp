#include "lapknot/engine/realtime.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>
#include <utility>

#include "lapknot/common/content_hash.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/physics/environment.hpp"

namespace lapknot::engine {

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// An upper bound of the thread's stiffness at a node: its links' stretch stiffness.
double node_stretch_stiffness(const physics::ThreadModel& model, int node) {
  double k = 0;
  if (node > 0) k += model.stretch_stiffness[node - 1];
  if (node + 1 < model.node_count) k += model.stretch_stiffness[node];
  return k;
}

// Where a failed step failed, for its fault event: " (node 12)" or " (node 12, link 12 at 45.2 N)".
std::string fault_place(const physics::StepReport& report) {
  if (report.node < 0) return "";
  char text[64];
  if (report.link >= 0) {
    std::snprintf(text, sizeof text, " (node %d, link %d at %.1f N)", report.node, report.link, report.tension);
  } else {
    std::snprintf(text, sizeof text, " (node %d)", report.node);
  }
  return text;
}
}  // namespace

void WallClockPacer::wait_until(double seconds) const {
  std::this_thread::sleep_until(start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds)));
}

double WallClockPacer::elapsed() const { return seconds_since(start_); }

struct RealtimeLoop::Instrument {
  InstrumentMount mount;
  hw::InstrumentDevice* device = nullptr;
  std::unique_ptr<hw::SampleGuard> guard;
  std::unique_ptr<hw::ForceOutput> output;
  hw::DeviceSample sample;      // after the guard
  Vec3 tip = Vec3::Zero(), previous_tip = Vec3::Zero();
  bool have_tip = false;
  double previous_jaw = 1;
  bool fault = false, ended = false;
  int held = -1;                // thread node held (-2: the environment's needle)
  // The simulated point coupled to the device: the held node's proxy (thread-only scenes) or the
  // instrument's tip (scenes with an environment).
  physics::Coupling coupling;
  bool coupled = false;         // environment scenes: the tip's coupling has started
  Vec3 thread_force = Vec3::Zero();  // force of the thread on the held node, last step
  Vec3 grip_offset_T = Vec3::Zero();  // held node relative to the tip at grasp, tool frame
  Vec3 hand_force_world = Vec3::Zero();
  hw::ForceCommand sent;
  hw::GuidanceField guidance;   // inactive without a reference path
  Vec3 previous_tip_D = Vec3::Zero();
  hw::EventCues cues;           // with guidance only
  int cue_held = -1;            // `held` as the cues last saw it (a grasp: from < 0 to a node)
};

std::vector<InstrumentMount> default_mounts() {
  InstrumentMount left, right;
  left.name = "left";
  left.pivot_world = Vec3(-0.08, 0, 0.12);
  right.name = "right";
  right.pivot_world = Vec3(0.08, 0, 0.12);
  return {left, right};
}

std::vector<InstrumentMount> scene_mounts(const Scene& scene) {
  std::vector<InstrumentMount> mounts = default_mounts();
  if (scene.environment) {
    const auto& defined = scene.environment->instruments;
    for (std::size_t i = 0; i < defined.size() && i < mounts.size(); ++i) mounts[i].pivot_world = defined[i].pose.pivot;
  }
  return mounts;
}

RealtimeLoop::RealtimeLoop(const Scene& scene, std::vector<InstrumentMount> mounts,
                           std::vector<hw::InstrumentDevice*> devices, LoopOptions options)
    : scene_(scene), options_(options), state_(scene.initial) {
  sim_ = std::make_unique<physics::Simulator>(scene.model, scene.options);
  if (scene.environment) {
    physics::EnvironmentDefinition definition = *scene.environment;
    definition.jaws_hold_pinched_thread = definition.jaws_hold_pinched_thread || options_.couple_instruments;
    // The coupled instrument model holds a pinched link and leaves the thread beside a grip alone
    // (docs/robustness.md, "The grip's ring").
    definition.jaws_leave_grip_alone = definition.jaws_leave_grip_alone || options_.couple_instruments;
    environment_ = std::make_unique<physics::Environment>(std::move(definition), scene.model);
  }
  instruments_.resize(mounts.size());
  for (std::size_t i = 0; i < mounts.size(); ++i) {
    Instrument& inst = instruments_[i];
    inst.mount = mounts[i];
    inst.device = i < devices.size() ? devices[i] : nullptr;
    const hw::DeviceLimits limits = inst.device ? inst.device->limits() : hw::DeviceLimits{};
    inst.coupling = physics::Coupling(environment_ ? options_.instrument_coupling : options_.coupling);
    inst.guard = std::make_unique<hw::SampleGuard>(limits, options_.guard);
    inst.output = std::make_unique<hw::ForceOutput>(limits, options_.force);
    if (i < options_.guidance_paths.size() && options_.guidance_paths[i]) {
      inst.guidance = hw::GuidanceField(options_.guidance_paths[i], options_.guidance);
      inst.cues = hw::EventCues(options_.cues, options_.tick);
    }
  }
  raw_samples_.resize(mounts.size());
  statuses_.assign(mounts.size(), hw::ReadStatus::no_data);
  sent_.resize(mounts.size());
  controls_.reserve(scene.controls.size() + mounts.size());
  scene_controls_.reserve(scene.controls.size());
  tick_seconds_.reserve(1 << 16);
  snapshot_.thread.reserve(static_cast<std::size_t>(scene.model.node_count));
}

RealtimeLoop::~RealtimeLoop() {
  if (sim_) sim_->set_environment(nullptr);
}

void RealtimeLoop::set_substep_observer(physics::Simulator::SubstepObserver observer) {
  sim_->set_substep_observer(std::move(observer));
}

const physics::ThreadState& RealtimeLoop::state() const { return state_; }
const physics::Simulator& RealtimeLoop::simulator() const { return *sim_; }
Vec3 RealtimeLoop::tip_world(int i) const { return instruments_[i].tip; }
int RealtimeLoop::held_node(int i) const { return std::max(-1, instruments_[i].held); }
bool RealtimeLoop::holds_needle(int i) const { return instruments_[i].held == -2; }
const hw::ForceCommand& RealtimeLoop::force_sent(int i) const { return instruments_[i].sent; }
const hw::DeviceSample& RealtimeLoop::sample(int i) const { return instruments_[i].sample; }
const InstrumentMount& RealtimeLoop::mount(int i) const { return instruments_[i].mount; }
const hw::GuidanceField& RealtimeLoop::guidance(int i) const { return instruments_[i].guidance; }
const hw::EventCues& RealtimeLoop::cues(int i) const { return instruments_[i].cues; }
void RealtimeLoop::cue_square_throw() {
  for (Instrument& inst : instruments_) inst.cues.square_throw_laid();  // disabled without guidance
}
Vec3 RealtimeLoop::thread_force(int i) const { return instruments_[i].held != -1 ? instruments_[i].thread_force : Vec3::Zero(); }
bool RealtimeLoop::has_device(int i) const { return instruments_[i].device != nullptr; }

void RealtimeLoop::emit(hw::EventKind kind, int instrument, std::uint32_t code, std::string text) {
  LoopEvent e{tick_, time(), kind, instrument, code, std::move(text)};
  if (recorder_) {
    hw::RecordedEvent r;
    r.tick = e.tick;
    r.kind = e.kind;
    r.instrument = instrument < 0 ? hw::kNoInstrument : static_cast<std::uint8_t>(instrument);
    r.code = code;
    r.text = e.text;
    events_.push_back(std::move(e));
    try {
      recorder_->write_event(r);
    } catch (const InputError& failure) {
      recording_failed(failure.what());
    }
    return;
  }
  events_.push_back(std::move(e));
}

void RealtimeLoop::record_tick() {
  try {
    recorder_->write_tick(tick_, raw_samples_, statuses_, sent_);
  } catch (const InputError& failure) {
    recording_failed(failure.what());
  }
}

void RealtimeLoop::recording_failed(const std::string& why) {
  // A recording that cannot be written (a full disk) ends the session cleanly instead of going on
  // unrecorded: an attempt that cannot be replayed cannot be re-scored, and a full disk does not
  // empty itself. Reported once (the writer is let go first), counted, the force ramped to zero.
  recorder_ = nullptr;
  ++stats_.recording_failures;
  emit(hw::EventKind::fault, -1, kRecordingFailedFault, "recording stopped: " + why + "; the session ends here");
  over_ = true;
  if (stats_.stopped_because.empty()) stats_.stopped_because = "recording failed";
  ramp_force_down(options_.paced);
}

// One tick, top-down: read the devices (guard, grasp, couple), step the physics, send the force,
// record, publish, watch the budget. Any exception from a step ends the session as a failed
// recording does (tick_failed): it never leaves the loop with a force still on the hand.
bool RealtimeLoop::tick() noexcept {
  if (over_) return false;
  const auto wall_start = Clock::now();
  try {
    const bool devices_ended = read_devices();
    const bool physics_fault = step_physics();
    send_force(physics_fault);
    if (recorder_) record_tick();
    if (snapshots_ && tick_ % static_cast<std::uint64_t>(options_.snapshot_every) == 0) publish_snapshot();
    ++tick_;
    ++stats_.ticks;
    watch_tick_time(seconds_since(wall_start));
    if (devices_ended && !over_) {
      over_ = true;
      stats_.stopped_because = "devices ended";
    }
  } catch (const std::exception& failure) {
    tick_failed(failure.what());
  } catch (...) {
    tick_failed("an exception that is not a std::exception");
  }
  return !over_;
}

void RealtimeLoop::tick_failed(const char* why) noexcept {
  // The tick stopped part way (a device, the physics or a writer threw): the state is what the
  // step left, which no replay would reproduce, so the session ends here, as when the recording
  // fails: one event, a counter, the force ramped to zero. Nothing in here may throw again.
  ++stats_.tick_failures;
  over_ = true;
  try {
    if (stats_.stopped_because.empty()) stats_.stopped_because = "tick failed";
    emit(hw::EventKind::fault, -1, kTickFailedFault, std::string("tick failed: ") + why + "; force to zero, the session ends here");
  } catch (...) {
    // Out of memory for the event: the counter and the end say it.
  }
  try {
    ramp_force_down(options_.paced);
  } catch (...) {
    // A device that cannot be written to cannot be given zero force either; the others were.
  }
}

bool RealtimeLoop::read_devices() {
  // Returns whether every device's stream has ended (instruments without a device do not count).
  const double t = time();
  bool any_device = false, all_ended = true;
  for (std::size_t i = 0; i < instruments_.size(); ++i) {
    Instrument& inst = instruments_[i];
    if (!inst.device) {
      statuses_[i] = hw::ReadStatus::no_data;
      continue;
    }
    any_device = true;
    read_device(inst, static_cast<int>(i), t);
    all_ended = all_ended && inst.ended;
    move_instrument(inst, static_cast<int>(i));
  }
  return any_device && all_ended;
}

void RealtimeLoop::read_device(Instrument& inst, int i, double t) {
  // The sample at t, checked by the guard (a fault holds the last good pose); what the device has
  // to say (a tracker's STATUS text, a tool name nobody sends) is an event.
  hw::DeviceSample raw = inst.sample;
  statuses_[i] = inst.device->read(t, raw);
  raw_samples_[i] = raw;
  inst.sample = raw;
  const hw::GuardVerdict verdict = inst.guard->check(statuses_[i], inst.sample, t);
  if (verdict.fault_began) {
    ++stats_.device_faults;
    emit(hw::EventKind::fault, i, static_cast<std::uint32_t>(verdict.fault),
         std::string("device ") + std::string(hw::to_string(verdict.fault)) + ": holding the last good pose, force to zero");
  }
  if (verdict.fault_ended) emit(hw::EventKind::custom, i, 0, "device recovered");
  for (std::string text; inst.device->take_message(text);) {
    emit(hw::EventKind::custom, i, hw::kDeviceMessageEvent, std::move(text));
  }
  inst.fault = verdict.fault_active;
  inst.ended = statuses_[i] == hw::ReadStatus::end_of_stream;
}

void RealtimeLoop::move_instrument(Instrument& inst, int i) {
  // The tip where the sample puts it; with an environment, the environment's instrument is posed
  // (and grasps itself); else the jaws take or let go a node and the held node's proxy is coupled.
  inst.previous_tip = inst.tip;
  inst.tip = inst.mount.pivot_world + inst.mount.R_world_D * hw::tip_position_D(inst.sample);
  const Eigen::Matrix3d R_world_tool =
      inst.mount.R_world_D * hw::tool_rotation_D(inst.sample.direction_D, inst.sample.roll_rad);
  const Vec3 tip_velocity = inst.have_tip ? Vec3((inst.tip - inst.previous_tip) / options_.tick) : Vec3::Zero();
  inst.have_tip = true;
  if (environment_) {
    if (i < environment_->instrument_count()) pose_environment_instrument(inst, i, tip_velocity);
    return;
  }
  if (!inst.fault) grasp_or_release(inst, i, R_world_tool);
  couple_held_node(inst, R_world_tool, tip_velocity);
}

void RealtimeLoop::grasp_or_release(Instrument& inst, int i, const Eigen::Matrix3d& R_world_tool) {
  // Jaws closing past close_below take the nearest free node within reach of their centre;
  // opening past open_above lets it go (the gap between the two is the hysteresis).
  const double jaw = inst.sample.jaw_opening;
  if (inst.held < 0 && jaw < options_.grasp.close_below && inst.previous_jaw >= options_.grasp.close_below) {
    const Vec3 direction = inst.mount.R_world_D * inst.sample.direction_D;
    const Vec3 centre = inst.tip + 0.5 * options_.grasp.jaw_length * direction;
    int best = -1;
    double best_distance = options_.grasp.reach;
    for (int n = 0; n < scene_.model.node_count; ++n) {
      bool taken = false;
      for (const Instrument& other : instruments_) taken = taken || other.held == n;
      const double d = (state_.position[n] - centre).norm();
      if (!taken && d <= best_distance) best = n, best_distance = d;
    }
    if (best >= 0) {
      inst.held = best;
      // The node is held where it was taken (no jump): its offset from the tip turns with the tool.
      inst.grip_offset_T = R_world_tool.transpose() * (state_.position[best] - inst.tip);
      inst.coupling.reset(state_.position[best]);
      inst.thread_force.setZero();
      emit(hw::EventKind::grasp, i, static_cast<std::uint32_t>(best), "node " + std::to_string(best) + " grasped");
    }
  } else if (inst.held >= 0 && jaw > options_.grasp.open_above) {
    emit(hw::EventKind::release, i, static_cast<std::uint32_t>(inst.held), "node " + std::to_string(inst.held) + " released");
    inst.held = -1;
  }
  inst.previous_jaw = jaw;
}

void RealtimeLoop::couple_held_node(Instrument& inst, const Eigen::Matrix3d& R_world_tool, const Vec3& tip_velocity) {
  // The held node's proxy, pulled by the coupling and by the thread (its stiffness bounded by the
  // node's two links' stretch stiffness); the hand feels the coupling spring.
  inst.hand_force_world.setZero();
  if (inst.held < 0) return;
  const Vec3 grip = inst.tip + R_world_tool * inst.grip_offset_T;
  inst.coupling.advance(grip, tip_velocity, inst.thread_force, node_stretch_stiffness(scene_.model, inst.held),
                        options_.tick);
  inst.hand_force_world = inst.coupling.force_on_handle(grip, tip_velocity);
}

bool RealtimeLoop::step_physics() {
  // As many physics steps as the scene's dt asks per tick; the first fault ends the tick's
  // stepping. Returns whether there was one.
  const double dt = options_.tick;
  const double t = time();
  const int steps = std::max(1, static_cast<int>(std::lround(dt / scene_.dt)));
  const double h = dt / steps;
  bool physics_fault = false;
  for (int s = 1; s <= steps && !physics_fault; ++s) {
    const std::size_t first_grasp = gather_controls(t + s * h, static_cast<double>(s) / steps);
    const physics::StepReport report =
        environment_ ? environment_->step(*sim_, state_, controls_, h) : sim_->step(state_, controls_, h);
    ++stats_.physics_steps;
    physics_fault = report.status != physics::StepStatus::Ok;
    if (physics_fault) {
      physics_step_failed(report);
    } else {
      physics_step_taken(first_grasp);
    }
  }
  if (physics_fault) {
    hold_after_physics_fault();
  } else if (environment_) {
    tick_environment_instruments();
  }
  return physics_fault;
}

std::size_t RealtimeLoop::gather_controls(double at, double fraction) {
  // The scene's controls at `at` (but not on a node an instrument holds), then one per held node
  // at its proxy, `fraction` of the way through this tick's motion. Returns where the grasps begin.
  controls_at(scene_, scene_.initial, at, scene_controls_);
  controls_.clear();
  for (const physics::ControlNode& c : scene_controls_) {
    bool held = false;
    for (const Instrument& inst : instruments_) held = held || (!environment_ && inst.held == c.node);
    if (!held) controls_.push_back(c);
  }
  const std::size_t first_grasp = controls_.size();
  for (const Instrument& inst : instruments_) {
    if (environment_ || inst.held < 0) continue;  // the environment adds its own grasp controls
    physics::ControlNode c;
    c.node = inst.held;
    const physics::Coupling& proxy = inst.coupling;
    c.position = proxy.before() + fraction * (proxy.position() - proxy.before());
    controls_.push_back(c);
  }
  return first_grasp;
}

void RealtimeLoop::physics_step_failed(const physics::StepReport& report) {
  ++stats_.physics_faults;
  ++fault_streak_;
  emit(hw::EventKind::fault, -1, 100 + static_cast<std::uint32_t>(report.status),
       "physics " + std::string(physics::to_string(report.status)) + " at " + std::string(report.stage) +
           fault_place(report) + ": state restored, force to zero");
  if (fault_streak_ >= options_.fault_limit) {
    over_ = true;
    stats_.stopped_because = "fault limit";
  }
}

void RealtimeLoop::physics_step_taken(std::size_t first_grasp) {
  // A break is an event; each held node's control force is the thread's pull on it.
  fault_streak_ = 0;
  if (const physics::LinkBreak& b = sim_->last_break(); b.link >= 0) {
    char text[128];
    std::snprintf(text, sizeof text, "suture broken at %.3f s, link %d, tension %.1f N", b.time, b.link, b.tension);
    emit(hw::EventKind::breakage, -1, static_cast<std::uint32_t>(b.link), text);
  }
  std::size_t k = first_grasp;
  for (Instrument& inst : instruments_) {
    if (!environment_ && inst.held >= 0) inst.thread_force = sim_->control_forces()[k++];
  }
}

void RealtimeLoop::hold_after_physics_fault() {
  for (Instrument& inst : instruments_) {
    inst.thread_force.setZero();
    // The world did not take the step: an instrument's tip stays where the world has it (the
    // hand moves on; the coupling stretches and takes the tip there once the world can follow).
    if (environment_ && options_.couple_instruments && inst.coupled) inst.coupling.undo();
  }
}

void RealtimeLoop::send_force(bool physics_fault) {
  // The coupling force in the device frame (plus the cues under guidance), shaped by ForceOutput:
  // ramped to zero on a device or physics fault, when the watchdog says so, or once over.
  const bool watchdog_zero = options_.paced && overrun_streak_ >= options_.overrun_limit;
  // Over already (a recording that failed this tick, its force ramped down): it stays at zero.
  const bool ended_zero = over_;
  for (std::size_t i = 0; i < instruments_.size(); ++i) {
    Instrument& inst = instruments_[i];
    hw::ForceCommand desired;
    desired.tip_force_D = inst.mount.R_world_D.transpose() * inst.hand_force_world;
    const bool zero = inst.fault || physics_fault || watchdog_zero || ended_zero;
    if (inst.device && inst.guidance.active()) add_guidance(inst, zero, desired);
    inst.sent = inst.output->shape(desired, zero, options_.tick);
    sent_[i] = inst.sent;
    if (inst.device) inst.device->write(inst.sent);
  }
}

void RealtimeLoop::watch_tick_time(double elapsed) {
  // The watchdog: a tick over its budget is an overrun; overrun_limit of them in a row (paced)
  // zero the force until a tick keeps its budget again.
  if (tick_seconds_.size() < tick_seconds_.capacity()) tick_seconds_.push_back(static_cast<float>(elapsed));
  if (elapsed > options_.tick_budget) {
    ++stats_.overruns;
    if (++overrun_streak_ == options_.overrun_limit && options_.paced) {
      emit(hw::EventKind::fault, -1, 200, "watchdog: " + std::to_string(options_.overrun_limit) +
                                              " ticks in a row over budget, force to zero");
    }
  } else {
    overrun_streak_ = 0;
  }
}

void RealtimeLoop::add_guidance(Instrument& inst, bool fault, hw::ForceCommand& desired) {
  // The hand's tip in D as the device has it (after the guard), its velocity by the last tick's
  // difference; the cue is zero at once on a fault. Only a non-zero cue is added, so a stage of
  // level 0 sends the coupling force bit for bit as without guidance.
  const Vec3 tip_D = hw::tip_position_D(inst.sample);
  const Vec3 velocity_D = tick_ > 0 ? Vec3((tip_D - inst.previous_tip_D) / options_.tick) : Vec3::Zero();
  inst.previous_tip_D = tip_D;
  const Vec3& cue = inst.guidance.update(tick_, tip_D, velocity_D, fault);
  if (cue.squaredNorm() > 0) desired.tip_force_D += cue;
  // The event cues ride on the same path: a detent when the jaws close on the thread (not the
  // needle), a buzz while the most loaded link nears the breaking load.
  const bool grasped = inst.held >= 0 && inst.cue_held < 0;
  inst.cue_held = inst.held;
  const Vec3& event_cue =
      inst.cues.update(grasped, tension_ratio(), inst.sample.direction_D, inst.guidance.gains().level, fault);
  if (event_cue.squaredNorm() > 0) desired.tip_force_D += event_cue;
}

// The most loaded intact link's tension over the suture's breaking load (0 without one). Read
// from the state only, after the step: the physics is the same with cues or without.
double RealtimeLoop::tension_ratio() const {
  const physics::ThreadModel& model = sim_->model();
  if (!(model.breaking_load > 0)) return 0;
  double highest = 0;
  for (int link = 0; link < model.link_count(); ++link) {
    if (state_.intact(link)) highest = std::max(highest, physics::link_tension(model, state_, link));
  }
  return highest / model.breaking_load;
}

void RealtimeLoop::pose_environment_instrument(Instrument& inst, int i, const Vec3& tip_velocity) {
  // The environment grasps; its instrument is posed from the device (the held pose during a
  // fault), with the device's roll and jaws.
  const physics::InstrumentFeedback& fb = environment_->grasp().instruments[i];
  physics::TrocarPose pose;
  pose.pivot = inst.mount.pivot_world;
  pose.direction = inst.mount.R_world_D * inst.sample.direction_D;
  pose.depth = inst.sample.insertion_depth_m;
  pose.roll = inst.sample.roll_rad;
  pose.jaw_opening = inst.sample.jaw_opening;
  if (!options_.couple_instruments) {
    // Rigid: the tip is where the device is (the hand's force comes from this tick's step:
    // tick_environment_instruments).
    environment_->set_instrument_pose(i, pose);
    return;
  }
  // Coupled: the tip follows the device's through the coupling, pulled back by what the
  // instrument holds and touches (their stiffness bounded by the held node's links, the needle's
  // first link and the contacts' penalty stiffness); the shaft goes from the trocar to that tip.
  if (!inst.coupled) inst.coupling.reset(inst.tip);
  inst.coupled = true;
  const physics::ThreadModel& model = scene_.model;
  double load_stiffness = fb.contact_stiffness;
  if (fb.grasped_node >= 0) load_stiffness += node_stretch_stiffness(model, fb.grasped_node);
  if (fb.holds_needle) load_stiffness += node_stretch_stiffness(model, 0);
  inst.coupling.advance(inst.tip, tip_velocity, fb.force + fb.contact_force, load_stiffness, options_.tick);
  const Vec3 shaft = inst.coupling.position() - inst.mount.pivot_world;
  pose.direction = shaft.normalized();
  pose.depth = shaft.norm();
  environment_->set_instrument_pose(i, pose);
  inst.hand_force_world = inst.coupling.force_on_handle(inst.tip, tip_velocity);
}

void RealtimeLoop::tick_environment_instruments() {
  // Grasp and release events, the force fed back, punctures and avulsion, from the environment.
  const physics::GraspState& grasp = environment_->grasp();
  for (std::size_t i = 0; i < instruments_.size() && i < grasp.instruments.size(); ++i) {
    Instrument& inst = instruments_[i];
    const physics::InstrumentFeedback& fb = grasp.instruments[i];
    const int held = fb.holds_needle ? -2 : fb.grasped_node;  // -2: the needle
    if (held != inst.held) {
      if (inst.held != -1) {
        emit(hw::EventKind::release, static_cast<int>(i), static_cast<std::uint32_t>(std::max(0, inst.held)),
             inst.held == -2 ? "needle released" : "node " + std::to_string(inst.held) + " released");
        events_.back().needle = inst.held == -2;
      }
      if (held != -1) {
        emit(hw::EventKind::grasp, static_cast<int>(i), static_cast<std::uint32_t>(std::max(0, held)),
             held == -2 ? "needle grasped" : "node " + std::to_string(held) + " grasped");
        events_.back().needle = held == -2;
      }
      inst.held = held;
    }
    inst.thread_force = fb.force;
    // Rigid instruments: the thread (or needle) pulls the instrument where it is held, and presses
    // on it where it lies on the shaft or jaws; the hand feels both. (Coupled: the coupling force,
    // set when the tip was posed.)
    if (!options_.couple_instruments) inst.hand_force_world = fb.force + fb.contact_force;
  }
  const auto& punctures = environment_->punctures();
  for (; punctures_seen_ < punctures.size(); ++punctures_seen_) {
    const physics::Puncture& p = punctures[punctures_seen_];
    // The scene's own stitch (time 0) is reported too, marked, so that a reader can tell it from
    // the trainee's punctures.
    const bool premade = p.time <= 0;
    char text[128];
    std::snprintf(text, sizeof text, "%s%s puncture %.2f mm from mark %d", premade ? "pre-made " : "",
                  p.entry ? "entry" : "exit", p.mark_distance_mm, p.nearest_mark);
    emit(hw::EventKind::puncture, -1, static_cast<std::uint32_t>(punctures_seen_), text);
    events_.back().premade = premade;
  }
  if (!avulsion_seen_ && environment_->pad().avulsed) {
    avulsion_seen_ = true;
    emit(hw::EventKind::avulsion, -1, 0, "the pad was pulled off its base");
  }
}

const LoopStats& RealtimeLoop::run(double max_duration) {
  const WallClockPacer pacer;
  const auto ticks = static_cast<std::uint64_t>(std::llround(max_duration / options_.tick));
  while (tick_ < ticks) {
    if (!tick()) break;
    if (options_.paced) pacer.wait_until(static_cast<double>(tick_) * options_.tick);
  }
  if (stats_.stopped_because.empty()) stats_.stopped_because = "duration";
  finish(pacer.elapsed());
  return stats_;
}

int RealtimeLoop::ramp_force_down(bool paced) {
  // The ramp reaches zero within fault_ramp_time_s (its step is fixed at its start); the bound
  // only guards against a configuration that would not.
  const int most = 2 + static_cast<int>(std::ceil(std::max(0.0, options_.force.fault_ramp_time_s) / options_.tick));
  const WallClockPacer pacer;
  int ticks = 0;
  for (bool any_force = true; any_force && ticks < most; ++ticks) {
    any_force = false;
    for (Instrument& inst : instruments_) {
      if (!inst.device) continue;
      const hw::ForceCommand& out = inst.output->shape(hw::ForceCommand{}, true, options_.tick);
      inst.device->write(out);
      any_force = any_force || !out.tip_force_D.isZero(0.0) || out.roll_torque_Nm != 0.0;
    }
    if (paced) pacer.wait_until((ticks + 1) * options_.tick);
  }
  return ticks;
}

void RealtimeLoop::finish(double wall_seconds) {
  stats_.wall_seconds = wall_seconds;
  if (tick_seconds_.empty()) return;
  std::vector<float> sorted = tick_seconds_;
  std::sort(sorted.begin(), sorted.end());
  stats_.tick_times.median = sorted[sorted.size() / 2];
  stats_.tick_times.p99 = sorted[std::min(sorted.size() - 1, sorted.size() * 99 / 100)];
  stats_.tick_times.max = sorted.back();
}

void RealtimeLoop::fill_snapshot(Snapshot& out) const {
  out.t = time();
  out.thread.assign(state_.position.begin(), state_.position.end());
  out.thread_parted = state_.parted;
  out.thread_diameter = scene_.model.diameter;
  for (std::size_t i = 0; i < instruments_.size() && i < out.instruments.size(); ++i) {
    const Instrument& inst = instruments_[i];
    InstrumentView& v = out.instruments[i];
    v.present = inst.device != nullptr;
    v.pivot = inst.mount.pivot_world;
    v.tip = inst.tip;
    v.direction = inst.mount.R_world_D * inst.sample.direction_D;
    if (environment_ && options_.couple_instruments && static_cast<int>(i) < environment_->instrument_count()) {
      // The simulated instrument (it follows the device through the coupling): what holds the thread.
      v.tip = environment_->instrument(static_cast<int>(i)).tip();
      v.direction = environment_->instrument(static_cast<int>(i)).direction();
    }
    v.roll = inst.sample.roll_rad;
    v.jaw_opening = inst.sample.jaw_opening;
    v.force = inst.mount.R_world_D * inst.sent.tip_force_D;
    v.grasped_node = std::max(-1, inst.held);
  }
  if (environment_) {
    const auto& def = environment_->definition();
    if (def.pad) {
      out.pad.present = true;
      out.pad.centre = def.pad->centre;
      out.pad.size = def.pad->size;
      out.pad.marks = def.pad->marks;
      out.pad.slit_start = def.pad->slit_start;
      out.pad.slit_end = def.pad->slit_end;
    }
    if (environment_->has_needle()) {
      out.needle.present = true;
      out.needle.arc = environment_->needle_points();
    }
    for (std::size_t i = 0; i < instruments_.size() && i < out.instruments.size(); ++i) {
      out.instruments[i].holds_needle = instruments_[i].held == -2;
    }
  }
  out.elapsed = time();
  out.message = events_.empty() ? std::string() : events_.back().text;
}

void RealtimeLoop::publish_snapshot() {
  fill_snapshot(snapshot_);
  snapshots_->publish(snapshot_);
}

std::uint64_t RealtimeLoop::state_hash() const {
  std::string bytes;
  auto add = [&](const void* p, std::size_t n) { bytes.append(static_cast<const char*>(p), n); };
  add(state_.position.data(), state_.position.size() * sizeof(Vec3));
  add(state_.velocity.data(), state_.velocity.size() * sizeof(Vec3));
  add(state_.torsion.data(), state_.torsion.size() * sizeof(double));
  add(state_.torsion_rate.data(), state_.torsion_rate.size() * sizeof(double));
  if (!state_.parted.empty()) add(state_.parted.data(), state_.parted.size() * sizeof(int));
  return fnv1a64(bytes);
}

}  // namespace lapknot::engine
