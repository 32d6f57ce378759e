// The real-time loop: grasp and lift with a scripted instrument, recording and bit-exact replay,
// fault injection (NaN, stall, disconnect, physics blow-up) always ending at zero force with an
// event, and the force never above the device's limit. Guidance (issue 31): the force felt is the
// coupling force plus the cue, each on its own terms, with the physics the same bit for bit; the
// sum is clamped; the cue is zero at once on a fault; a guided recording replays bit for bit.
#include "lapknot/engine/realtime.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <filesystem>
#include <atomic>
#include <random>
#include <stdexcept>
#include <thread>
#include <utility>
#include <unistd.h>

#include "lapknot/hw/cues.hpp"
#include "lapknot/hw/guidance.hpp"
#include "lapknot/hw/replay.hpp"
#include "lapknot/hw/scripted.hpp"
#include "lapknot/hw/variation.hpp"

#include "../hw/full_disk.hpp"

using namespace lapknot;
using engine::Vec3;

namespace {

engine::Scene hanging_scene() {
  return engine::parse_scene(nlohmann::json::parse(R"({
    "thread": {"material": {"preset": "nylon-3-0", "length": 0.15, "nodes": 60}},
    "shape": {"straight": {"start": [0, 0, 0], "direction": [1, 0, 0]}},
    "integrator": {"method": "implicit-euler", "dt": 0.001},
    "duration": 1,
    "controls": [{"node": 0, "kind": "pinned"}]
  })"),
                             "test-scene");
}

// The left trocar stands above the free end; the tool goes down with open jaws, closes on the end
// (node 59, at x = 0.15), lifts it 3 cm and holds.
engine::InstrumentMount mount_above_end() {
  engine::InstrumentMount m;
  m.name = "left";
  m.pivot_world = Vec3(0.15, 0, 0.12);
  return m;
}

// The jaws close within 20 ms, before the free end has fallen out of reach (2 mm).
const char* kLift = R"({"keyframes": [
  {"t": 0.0, "trocar": {"direction": [0, 0, -1], "depth": 0.1125}, "jaw": 1.0},
  {"t": 0.02, "trocar": {"direction": [0, 0, -1], "depth": 0.1125}, "jaw": 0.0},
  {"t": 0.5, "trocar": {"direction": [0, 0, -1], "depth": 0.0825}, "jaw": 0.0},
  {"t": 0.8, "trocar": {"direction": [0, 0, -1], "depth": 0.0825}, "jaw": 0.0}]})";

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("lapknot-test-" + std::to_string(::getpid()) + "-" + name)).string();
}

// The lift of 0.9 s recorded to `path` with `options`; the final state hash.
std::uint64_t record_lift(const engine::Scene& scene, const std::string& path, const engine::LoopOptions& options = {}) {
  hw::ScriptedDevice device(hw::parse_trajectory(kLift, "lift"));
  hw::RecordingHeader header;
  header.instruments = {{"left", "scripted", device.limits()}};
  hw::RecordingWriter writer(path, header);
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device}, options);
  loop.attach_recorder(&writer);
  loop.run(0.9);
  writer.close();
  return loop.state_hash();
}

// A device that serves a scripted pose, with faults injected at chosen ticks.
class FaultyDevice : public hw::InstrumentDevice {
 public:
  enum class Fault { None, NaN, Stall, Disconnect, Throw };
  FaultyDevice(hw::ScriptedTrajectory trajectory, Fault fault, double from, double to)
      : trajectory_(std::move(trajectory)), fault_(fault), from_(from), to_(to) {}
  void open() override {}
  hw::ReadStatus read(double t, hw::DeviceSample& sample) override {
    const bool faulty = t >= from_ && t < to_;
    if (faulty && fault_ == Fault::Stall) return hw::ReadStatus::no_data;
    if (faulty && fault_ == Fault::Disconnect) return hw::ReadStatus::disconnected;
    if (faulty && fault_ == Fault::Throw) throw std::runtime_error("the driver lost the device");
    sample = trajectory_.evaluate(t);
    if (faulty && fault_ == Fault::NaN) sample.insertion_depth_m = std::nan("");
    return t > trajectory_.end_time_s() ? hw::ReadStatus::end_of_stream : hw::ReadStatus::ok;
  }
  void write(const hw::ForceCommand& c) override { last = c; }
  std::string_view kind() const override { return "test"; }
  const hw::DeviceLimits& limits() const override { return limits_; }
  void close() override {}
  hw::ForceCommand last;
  hw::DeviceLimits limits_;

 private:
  hw::ScriptedTrajectory trajectory_;
  Fault fault_;
  double from_, to_;
};

// Guidance (issue 31): the reference is the lift with the tip `offset_D` away (an expert who worked
// beside where this trainee works), sampled as the loop samples its devices.
std::shared_ptr<const hw::ReferencePath> offset_reference(const Vec3& offset_D) {
  hw::HandVariation variation;
  variation.tip_offset_m = offset_D;
  hw::VariedDevice reference(std::make_unique<hw::ScriptedDevice>(hw::parse_trajectory(kLift, "lift")), variation);
  reference.open();
  return std::make_shared<const hw::ReferencePath>(hw::reference_from_device(reference, 1e-3, 2.0, "offset lift"));
}

engine::LoopOptions guided(std::shared_ptr<const hw::ReferencePath> path, double k, double c, double cap = 3.0) {
  engine::LoopOptions options;
  options.guidance_paths = {std::move(path)};
  options.guidance.mode = hw::GuidanceMode::time_indexed;
  options.guidance.stiffness_N_per_m = k;
  options.guidance.damping_Ns_per_m = c;
  options.guidance.max_force_N = cap;
  return options;
}

}  // namespace

TEST(RealtimeLoop, GraspsTheEndLiftsItAndFeelsTheThread) {
  const engine::Scene scene = hanging_scene();
  hw::ScriptedDevice device(hw::parse_trajectory(kLift, "lift"));
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  const auto& stats = loop.run(1.0);
  EXPECT_EQ(stats.stopped_because, "devices ended");
  ASSERT_GE(loop.events().size(), 1u);
  EXPECT_EQ(loop.events().front().kind, hw::EventKind::grasp);
  EXPECT_EQ(loop.events().front().code, 59u);
  EXPECT_EQ(loop.held_node(0), 59);
  // The tool rose 3 cm. The end was taken where it was, after falling at most 2 mm in the 20 ms
  // the jaws took to close, and the coupling sags by F / k ~ 1 mN / 300 N/m = 3 um under the load.
  EXPECT_GT(loop.state().position[59].z(), 0.03 - 2.1e-3);
  EXPECT_LT(loop.state().position[59].z(), 0.03 + 1e-4);
  // The hand carries (about) half the thread's weight and the pull of the pinned end: a force
  // pointing down and towards the pin, larger than half the weight, far below the 30 N limit.
  const Vec3 f = device.last_command().tip_force_D;
  const double half_weight = 0.5 * scene.model.total_mass() * 9.81;
  EXPECT_LT(f.z(), -0.5 * half_weight);
  EXPECT_LT(f.norm(), 1.0);
  EXPECT_EQ(stats.physics_faults, 0u);
}

// Issue 26.1: a session that ends (here mid-lift, as a signal would end it) leaves no force on the
// hand: the fault ramp takes the force sent to zero within its 50 ms, without a tick of physics or
// recording, so the state (and a replay of the recording) is what it was.
TEST(RealtimeLoop, RampingTheForceDownAtTheEndTouchesNeitherThePhysicsNorTheTicks) {
  const engine::Scene scene = hanging_scene();
  FaultyDevice device(hw::parse_trajectory(kLift, "lift"), FaultyDevice::Fault::None, 0, 0);
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  loop.run(0.6);
  ASSERT_GT(device.last.tip_force_D.norm(), 1e-4);
  const std::uint64_t hash = loop.state_hash();
  const std::uint64_t ticks = loop.tick_count();
  const int ramp = loop.ramp_force_down(false);
  EXPECT_GE(ramp, 40);
  EXPECT_LE(ramp, 52);
  EXPECT_EQ(device.last.tip_force_D, Vec3::Zero());
  EXPECT_EQ(device.last.roll_torque_Nm, 0.0);
  EXPECT_EQ(loop.state_hash(), hash);
  EXPECT_EQ(loop.tick_count(), ticks);
}

TEST(RealtimeLoop, ARecordingThatCannotBeWrittenEndsTheSessionCleanlyAtZeroForce) {
  // The disk fills up 0.3 s into the lift, while the hand holds the thread: the tick does not
  // throw, the failure is one event and a counter, the force is ramped to zero, the session ends,
  // and the recording keeps the ticks flushed before the failure.
  const engine::Scene scene = hanging_scene();
  const std::string path = temp_path("full-disk.lkrec");
  FaultyDevice device(hw::parse_trajectory(kLift, "lift"), FaultyDevice::Fault::None, 0, 0);
  hw::RecordingHeader header;
  header.instruments = {{"left", "test", device.limits()}};
  hw::RecordingWriterConfig config;
  config.flush_every_records = 100;
  hw::RecordingWriter writer(path, header, config);
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  loop.attach_recorder(&writer);
  while (loop.tick_count() < 300) ASSERT_TRUE(loop.tick());
  ASSERT_GT(device.last.tip_force_D.norm(), 1e-4);  // the hand feels the thread
  ASSERT_TRUE(lapknot::test::fill_disk_under(path));
  bool more = true;
  while (more && loop.tick_count() < 600) ASSERT_NO_THROW(more = loop.tick()) << loop.tick_count();
  EXPECT_FALSE(more);
  EXPECT_EQ(loop.stats().recording_failures, 1u);
  EXPECT_EQ(loop.stats().stopped_because, "recording failed");
  EXPECT_EQ(device.last.tip_force_D, Vec3::Zero());
  EXPECT_EQ(device.last.roll_torque_Nm, 0.0);
  int reported = 0;
  for (const engine::LoopEvent& e : loop.events()) {
    if (e.code != engine::kRecordingFailedFault) continue;
    ++reported;
    EXPECT_EQ(e.kind, hw::EventKind::fault);
    EXPECT_EQ(e.text.rfind("recording stopped: ", 0), 0u) << e.text;
    EXPECT_NE(e.text.find("No space left on device"), std::string::npos) << e.text;
  }
  EXPECT_EQ(reported, 1);
  EXPECT_FALSE(loop.tick());                                    // over, and says so
  EXPECT_NO_THROW(loop.add_event(hw::EventKind::custom, -1, 1, "after the end"));  // not written
  EXPECT_NO_THROW(writer.close());
  const hw::Recording kept = hw::read_recording(path);
  EXPECT_TRUE(kept.truncated);
  // Three flushes of 100 records (ticks and the grasp event) reached the disk before it filled.
  ASSERT_GE(kept.ticks.size(), 298u);
  EXPECT_LE(kept.ticks.size(), 300u);
  EXPECT_EQ(kept.ticks.back(), kept.ticks.size() - 1);
  std::filesystem::remove(path);
}

TEST(RealtimeLoop, AnEventThatCannotBeWrittenMidTickLeavesTheForceAtZeroToo) {
  // The failing write is the "device recovered" event, early in a tick whose force would rise
  // again after the fault: the force sent at the end of that tick stays zero.
  const engine::Scene scene = hanging_scene();
  const auto disconnected = [] {
    return FaultyDevice(hw::parse_trajectory(kLift, "lift"), FaultyDevice::Fault::Disconnect, 0.30, 0.35);
  };
  const auto recovered_this_tick = [](const engine::RealtimeLoop& loop) {
    for (const engine::LoopEvent& e : loop.events()) {
      if (e.text == "device recovered" && e.tick + 1 == loop.tick_count()) return true;
    }
    return false;
  };
  std::uint64_t recovery = 0;  // the tick of the recovery, from a run without a recording
  {
    FaultyDevice device = disconnected();
    engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
    while (loop.tick_count() < 600 && loop.tick() && !recovered_this_tick(loop)) {
    }
    ASSERT_TRUE(recovered_this_tick(loop));
    recovery = loop.tick_count() - 1;
    ASSERT_GT(device.last.tip_force_D.norm(), 0.0);  // the force rises again in that tick
  }
  const std::string path = temp_path("full-disk-event.lkrec");
  FaultyDevice device = disconnected();
  hw::RecordingHeader header;
  header.instruments = {{"left", "test", device.limits()}};
  hw::RecordingWriterConfig config;
  config.flush_every_records = 1;  // each record is written as it comes: the event's write fails
  hw::RecordingWriter writer(path, header, config);
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  loop.attach_recorder(&writer);
  while (loop.tick_count() < recovery) ASSERT_TRUE(loop.tick());
  ASSERT_TRUE(lapknot::test::fill_disk_under(path));
  bool more = true;
  ASSERT_NO_THROW(more = loop.tick());
  EXPECT_FALSE(more);
  ASSERT_TRUE(recovered_this_tick(loop));
  EXPECT_EQ(loop.events().back().code, engine::kRecordingFailedFault);
  EXPECT_EQ(loop.stats().recording_failures, 1u);
  EXPECT_EQ(device.last.tip_force_D, Vec3::Zero());
  EXPECT_NO_THROW(writer.close());
  EXPECT_EQ(hw::read_recording(path).ticks.size(), recovery);
  std::filesystem::remove(path);
}

// Issue 27: a tick never throws. An exception from one of its steps is one fault event "tick
// failed: <why>", a counter and zero force on the hand, and the session ends cleanly.
static_assert(noexcept(std::declval<engine::RealtimeLoop&>().tick()));

namespace {
void expect_one_failed_tick(const engine::RealtimeLoop& loop, const FaultyDevice& device, const std::string& why) {
  EXPECT_EQ(loop.stats().tick_failures, 1u);
  EXPECT_EQ(loop.stats().stopped_because, "tick failed");
  EXPECT_EQ(device.last.tip_force_D, Vec3::Zero());
  EXPECT_EQ(device.last.roll_torque_Nm, 0.0);
  int reported = 0;
  for (const engine::LoopEvent& e : loop.events()) {
    if (e.code != engine::kTickFailedFault) continue;
    ++reported;
    EXPECT_EQ(e.kind, hw::EventKind::fault);
    EXPECT_EQ(e.text, "tick failed: " + why + "; force to zero, the session ends here");
  }
  EXPECT_EQ(reported, 1);
}
}  // namespace

TEST(RealtimeLoop, ADeviceThatThrowsMidLiftEndsTheSessionAtZeroForceAndIsCounted) {
  const engine::Scene scene = hanging_scene();
  FaultyDevice device(hw::parse_trajectory(kLift, "lift"), FaultyDevice::Fault::Throw, 0.3, 1.0);
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  while (loop.tick_count() < 300) ASSERT_TRUE(loop.tick());
  ASSERT_GT(device.last.tip_force_D.norm(), 1e-4);  // the hand feels the thread
  EXPECT_FALSE(loop.tick());
  EXPECT_EQ(loop.tick_count(), 300u);  // the failed tick is not counted as a tick
  expect_one_failed_tick(loop, device, "the driver lost the device");
  EXPECT_FALSE(loop.tick());  // over, and says so
  EXPECT_EQ(loop.stats().tick_failures, 1u);
}

TEST(RealtimeLoop, APhysicsStepThatThrowsEndsTheSessionAtZeroForceAndIsCounted) {
  // The sub-step observer runs inside the physics step: it throws on the 301st tick's.
  const engine::Scene scene = hanging_scene();
  FaultyDevice device(hw::parse_trajectory(kLift, "lift"), FaultyDevice::Fault::None, 0, 0);
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  loop.set_substep_observer([&loop](const physics::ThreadState&) {
    if (loop.tick_count() == 300) throw std::logic_error("a step that went wrong");
  });
  while (loop.tick_count() < 300) ASSERT_TRUE(loop.tick());
  ASSERT_GT(device.last.tip_force_D.norm(), 1e-4);
  EXPECT_FALSE(loop.tick());
  EXPECT_EQ(loop.tick_count(), 300u);
  EXPECT_EQ(loop.stats().physics_faults, 0u);  // not a numerical fault: a failed tick
  expect_one_failed_tick(loop, device, "a step that went wrong");
}

TEST(RealtimeLoop, ReplayOfARecordingReproducesThePhysicsBitForBit) {
  const engine::Scene scene = hanging_scene();
  const std::string path = temp_path("replay.lkrec");
  const std::uint64_t recorded_hash = record_lift(scene, path);
  hw::ReplayDevice replay(path, "left");
  replay.open();
  engine::RealtimeLoop again(scene, {mount_above_end()}, {&replay});
  again.run(0.9);
  EXPECT_EQ(again.state_hash(), recorded_hash);
  EXPECT_EQ(again.events().front().kind, hw::EventKind::grasp);
  std::filesystem::remove(path);
}

TEST(RealtimeLoop, DeviceFaultsHoldThePoseZeroTheForceAndAreRecorded) {
  const engine::Scene scene = hanging_scene();
  for (auto fault : {FaultyDevice::Fault::NaN, FaultyDevice::Fault::Stall, FaultyDevice::Fault::Disconnect}) {
    FaultyDevice device(hw::parse_trajectory(kLift, "lift"), fault, 0.6, 0.75);
    engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
    double force_before = 0;
    bool zero_during_fault = false;
    const Vec3 held_before = Vec3::Zero();
    (void)held_before;
    while (loop.time() < 0.8) {
      loop.tick();
      if (std::abs(loop.time() - 0.6) < 1e-9) force_before = device.last.tip_force_D.norm();
      // The ramp is 50 ms; the stale detector needs 50 ms to decide a stall is one.
      if (loop.time() > 0.72 && loop.time() < 0.75) zero_during_fault = zero_during_fault || device.last.tip_force_D.norm() == 0;
    }
    EXPECT_GT(force_before, 0) << static_cast<int>(fault);
    EXPECT_TRUE(zero_during_fault) << static_cast<int>(fault);
    bool recorded = false;
    for (const auto& e : loop.events()) recorded = recorded || e.kind == hw::EventKind::fault;
    EXPECT_TRUE(recorded) << static_cast<int>(fault);
    EXPECT_EQ(loop.stats().device_faults, 1u);
    // The thread is still held and finite.
    EXPECT_EQ(loop.held_node(0), 59);
    for (const auto& p : loop.state().position) ASSERT_TRUE(std::isfinite(p.norm()));
  }
}

// A device with something to say (issue 26: a tracker's STATUS text): the lift, and at 0.3 s a message.
class TalkingDevice : public hw::InstrumentDevice {
 public:
  void open() override {}
  hw::ReadStatus read(double t, hw::DeviceSample& sample) override {
    pending_ = pending_ || (t >= 0.3 && !said_);
    said_ = said_ || pending_;
    return lift_.read(t, sample);
  }
  void write(const hw::ForceCommand& c) override { lift_.write(c); }
  std::string_view kind() const override { return "test"; }
  const hw::DeviceLimits& limits() const override { return lift_.limits(); }
  void close() override {}
  bool take_message(std::string& text) override {
    if (!pending_) return false;
    pending_ = false;
    text = "igtl: STATUS from 'Left': code 4 (OCCLUDED): marker occluded";
    return true;
  }

 private:
  hw::ScriptedDevice lift_{hw::parse_trajectory(kLift, "lift")};
  bool pending_ = false, said_ = false;
};

TEST(RealtimeLoop, ADevicesMessagesAreRecordedAsEventsAndLeaveThePhysicsAlone) {
  const engine::Scene scene = hanging_scene();
  const std::string plain = temp_path("plain.lkrec"), talking = temp_path("talking.lkrec");
  const std::uint64_t hash = record_lift(scene, plain);
  TalkingDevice device;
  hw::RecordingHeader header;
  header.instruments = {{"left", "test", device.limits()}};
  hw::RecordingWriter writer(talking, header);
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  loop.attach_recorder(&writer);
  loop.run(0.9);
  writer.close();
  EXPECT_EQ(loop.state_hash(), hash);
  int messages = 0;
  for (const auto& e : loop.events()) {
    if (e.kind != hw::EventKind::custom || e.code != hw::kDeviceMessageEvent) continue;
    ++messages;
    EXPECT_EQ(e.instrument, 0);
    EXPECT_NEAR(e.t, 0.3, 1.5e-3);
    EXPECT_EQ(e.text, "igtl: STATUS from 'Left': code 4 (OCCLUDED): marker occluded");
  }
  EXPECT_EQ(messages, 1);
  int recorded = 0;
  for (const auto& e : hw::read_recording(talking).events) {
    recorded += e.kind == hw::EventKind::custom && e.code == hw::kDeviceMessageEvent && e.instrument == 0 &&
                e.text.find("marker occluded") != std::string::npos;
  }
  EXPECT_EQ(recorded, 1);
  std::filesystem::remove(plain);
  std::filesystem::remove(talking);
}

TEST(RealtimeLoop, APhysicsBlowUpIsAStatusNotACrash) {
  engine::Scene scene = hanging_scene();
  // The explicit scheme far past its stability limit, without sub-steps: every step blows up.
  scene.options.integrator = physics::Integrator::SemiImplicitEuler;
  scene.options.adaptive_substeps = false;
  scene.options.explicit_auto_substeps = false;
  hw::ScriptedDevice device(hw::parse_trajectory(kLift, "lift"));
  engine::LoopOptions options;
  options.fault_limit = 30;
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device}, options);
  const auto& stats = loop.run(1.0);
  EXPECT_EQ(stats.stopped_because, "fault limit");
  EXPECT_EQ(stats.physics_faults, 30u);
  EXPECT_EQ(device.last_command().tip_force_D.norm(), 0);
  for (const auto& p : loop.state().position) ASSERT_TRUE(std::isfinite(p.norm()));
}

TEST(RealtimeLoop, ForceNeverExceedsTheDeviceLimit) {
  // A tool yanking the held end far and fast: the coupling asks for more than the limit allows.
  const engine::Scene scene = hanging_scene();
  const char* yank = R"({"keyframes": [
    {"t": 0.0, "trocar": {"direction": [0, 0, -1], "depth": 0.1125}, "jaw": 1.0},
    {"t": 0.02, "trocar": {"direction": [0, 0, -1], "depth": 0.1125}, "jaw": 0.0},
    {"t": 0.3, "trocar": {"direction": [0.6, 0, -1], "depth": 0.05}, "jaw": 0.0},
    {"t": 0.5, "trocar": {"direction": [-0.6, 0.3, -1], "depth": 0.2}, "jaw": 0.0}]})";
  hw::DeviceLimits limits;
  limits.max_force_norm_N = 2.0;
  limits.max_force_per_axis_N = 1.5;
  hw::ScriptedDevice device(hw::parse_trajectory(yank, "yank"), limits);
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  double peak = 0, peak_axis = 0;
  while (loop.tick() && loop.time() < 0.6) {
    peak = std::max(peak, device.last_command().tip_force_D.norm());
    peak_axis = std::max(peak_axis, device.last_command().tip_force_D.cwiseAbs().maxCoeff());
  }
  EXPECT_GT(peak, 1.0);  // the limit was reached, so it was tested
  EXPECT_LE(peak, 2.0 + 1e-12);
  EXPECT_LE(peak_axis, 1.5 + 1e-12);
}

TEST(RealtimeLoop, SnapshotsReachAReaderWithoutBlockingTheLoop) {
  const engine::Scene scene = hanging_scene();
  hw::ScriptedDevice device(hw::parse_trajectory(kLift, "lift"));
  engine::SnapshotBuffer buffer;
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  loop.attach_snapshots(&buffer);
  std::atomic<bool> done{false};
  std::atomic<int> fresh{0};
  std::thread reader([&] {
    engine::Snapshot s;
    while (!done) {
      if (buffer.latest(s)) {
        // A complete snapshot: every node present and the time consistent with the tool.
        if (s.thread.size() == 60u) ++fresh;
      }
    }
  });
  loop.run(0.5);
  done = true;
  reader.join();
  EXPECT_GT(fresh.load(), 0);
  engine::Snapshot last;
  buffer.latest(last);
  EXPECT_TRUE(last.instruments[0].present);
  EXPECT_NEAR(last.t, 0.496, 0.02);
}

TEST(RealtimeLoop, SubstepObserverSeesEveryTicksSubstepsAndLeavesThePhysicsAlone) {
  // 0.75 s of the lift (its script ends at 0.8 s). The scene's dt is the tick, so each tick is one
  // physics step of last_substeps() sub-steps; the observer's last call in a tick sees the state
  // the tick ends with, and the run ends on the same bits as a run without an observer.
  const engine::Scene scene = hanging_scene();
  hw::ScriptedDevice device(hw::parse_trajectory(kLift, "lift"));
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device});
  long calls = 0;
  std::vector<Vec3> last_seen;
  loop.set_substep_observer([&](const physics::ThreadState& s) {
    ++calls;
    last_seen = s.position;
  });
  long total = 0;
  const std::size_t bytes = loop.state().position.size() * sizeof(Vec3);
  while (loop.tick_count() < 750) {
    calls = 0;
    ASSERT_TRUE(loop.tick());
    ASSERT_EQ(calls, loop.simulator().last_substeps()) << "tick " << loop.tick_count();
    ASSERT_EQ(std::memcmp(last_seen.data(), loop.state().position.data(), bytes), 0) << "tick " << loop.tick_count();
    total += calls;
  }
  EXPECT_EQ(total, loop.simulator().profile().substeps);
  EXPECT_EQ(loop.stats().physics_faults, 0u);
  hw::ScriptedDevice again_device(hw::parse_trajectory(kLift, "lift"));
  engine::RealtimeLoop again(scene, {mount_above_end()}, {&again_device});
  while (again.tick_count() < 750) ASSERT_TRUE(again.tick());
  EXPECT_EQ(again.state_hash(), loop.state_hash());
}

TEST(RealtimeGuidance, TheHandFeelsTheCouplingForcePlusKTimesItsFiveMillimetreOffset) {
  const engine::Scene scene = hanging_scene();
  const Vec3 offset_D(0.005, 0, 0);  // the reference is 5 mm beside the hand, all the way
  const double k = 200, c = 2;
  hw::ScriptedDevice plain_device(hw::parse_trajectory(kLift, "lift"));
  hw::ScriptedDevice guided_device(hw::parse_trajectory(kLift, "lift"));
  engine::RealtimeLoop plain(scene, {mount_above_end()}, {&plain_device});
  engine::RealtimeLoop cued(scene, {mount_above_end()}, {&guided_device}, guided(offset_reference(offset_D), k, c));
  int compared = 0;
  while (plain.time() < 0.85) {
    const bool more = plain.tick();
    cued.tick();
    // The same script at the same ticks: the velocities match, so the damper adds nothing and
    // the cue is k * offset = 1 N along +x, on top of the thread's pull through the coupling.
    const Vec3 cue = cued.guidance(0).force_D();
    ASSERT_NEAR((cue - k * offset_D).norm(), 0.0, 1e-9) << plain.time();
    const Vec3 felt = cued.force_sent(0).tip_force_D;
    const Vec3 coupling = plain.force_sent(0).tip_force_D;
    // ... and the grasp's detent (hw/cues.hpp), its own term, tested below.
    ASSERT_NEAR((felt - (coupling + cue + cued.cues(0).force_D())).norm(), 0.0, 1e-9) << plain.time();
    ++compared;
    if (!more) break;
  }
  EXPECT_GT(compared, 800);
  EXPECT_EQ(cued.held_node(0), 59);
  EXPECT_GT(plain.force_sent(0).tip_force_D.norm(), 1e-4);  // the thread pulled: the sum was tested
  // The physics never saw the cue.
  EXPECT_EQ(cued.state_hash(), plain.state_hash());
  EXPECT_NEAR(cued.guidance(0).stats().mean_force_N(), k * 0.005, 1e-9);
  EXPECT_NEAR(cued.guidance(0).stats().deviation_max_m, 0.005, 1e-12);
}

// The event cues (issue 31) ride on the guidance's path. With a spring of zero gains the only cue
// is the grasp's detent: it is felt from the grasp's tick, within its 0.5 N, gone after 40 ms, and
// not at all without guidance; the thread never feels it.
TEST(RealtimeGuidance, AGraspOfTheThreadIsFeltAsADetentOnlyUnderGuidance) {
  const engine::Scene scene = hanging_scene();
  hw::ScriptedDevice plain_device(hw::parse_trajectory(kLift, "lift"));
  hw::ScriptedDevice guided_device(hw::parse_trajectory(kLift, "lift"));
  engine::RealtimeLoop plain(scene, {mount_above_end()}, {&plain_device});
  engine::RealtimeLoop cued(scene, {mount_above_end()}, {&guided_device}, guided(offset_reference(Vec3::Zero()), 0, 0));
  std::int64_t first_cue_tick = -1, last_cue_tick = -1;
  double peak = 0;
  for (std::int64_t t = 0; plain.time() < 0.85; ++t) {
    const bool more = plain.tick();
    cued.tick();
    const Vec3 cue = cued.cues(0).force_D();
    ASSERT_EQ(plain.cues(0).force_D().norm(), 0.0) << "a cue without guidance, tick " << t;
    ASSERT_EQ(cued.guidance(0).force_D().norm(), 0.0) << "the spring has no gains";
    ASSERT_NEAR((cued.force_sent(0).tip_force_D - (plain.force_sent(0).tip_force_D + cue)).norm(), 0.0, 1e-9) << t;
    if (cue.norm() > 0) {
      if (first_cue_tick < 0) first_cue_tick = t;
      last_cue_tick = t;
      peak = std::max(peak, cue.norm());
      // Along the shaft, towards the hand.
      ASSERT_LT(cue.dot(cued.sample(0).direction_D), 0.0) << t;
    }
    if (!more) break;
  }
  ASSERT_FALSE(cued.events().empty());
  ASSERT_EQ(cued.events().front().kind, hw::EventKind::grasp);
  const auto grasp_tick = static_cast<std::int64_t>(cued.events().front().tick);
  EXPECT_EQ(first_cue_tick, grasp_tick) << "felt on the grasp's own tick";
  EXPECT_EQ(last_cue_tick, grasp_tick + 39) << "40 ms, then zero";
  EXPECT_LE(peak, hw::CueGains{}.detent_N);
  EXPECT_GT(peak, 0.99 * hw::CueGains{}.detent_N);
  EXPECT_EQ(cued.cues(0).stats().detents, 1u);
  EXPECT_EQ(cued.cues(0).stats().warnings, 0u) << "a lifted thread is nowhere near its breaking load";
  EXPECT_EQ(cued.state_hash(), plain.state_hash()) << "the physics felt the cue";
}

TEST(RealtimeGuidance, TheSumIsClampedAtTheDeviceLimit) {
  const engine::Scene scene = hanging_scene();
  hw::DeviceLimits limits;
  limits.max_force_norm_N = 2.0;
  limits.max_force_per_axis_N = 1.5;
  hw::ScriptedDevice device(hw::parse_trajectory(kLift, "lift"), limits);
  // 5 cm off at 100 N/m is 5 N asked, the cap (5 N) gives it: more than the device's 2 N.
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device}, guided(offset_reference(Vec3(0.03, 0, -0.04)), 100, 0, 5.0));
  double peak = 0, peak_axis = 0, peak_cue = 0;
  while (loop.tick() && loop.time() < 0.8) {
    peak = std::max(peak, device.last_command().tip_force_D.norm());
    peak_axis = std::max(peak_axis, device.last_command().tip_force_D.cwiseAbs().maxCoeff());
    peak_cue = std::max(peak_cue, loop.guidance(0).force_D().norm());
  }
  EXPECT_NEAR(peak_cue, 5.0, 1e-9);
  EXPECT_GT(peak, 1.9);
  EXPECT_LE(peak, 2.0 + 1e-12);
  EXPECT_LE(peak_axis, 1.5 + 1e-12);
}

TEST(RealtimeGuidance, OnAFaultTheCueIsZeroAtOnceAndTheForceRampsDown) {
  const engine::Scene scene = hanging_scene();
  FaultyDevice device(hw::parse_trajectory(kLift, "lift"), FaultyDevice::Fault::NaN, 0.6, 0.75);
  engine::RealtimeLoop loop(scene, {mount_above_end()}, {&device}, guided(offset_reference(Vec3(0, 0.005, 0)), 200, 2));
  double cue_before = 0, sent_before = 0;
  bool zero_within_ramp = false;
  while (loop.time() < 0.7) {
    loop.tick();
    const double t = loop.time();  // after the tick
    if (std::abs(t - 0.6) < 1e-9) {
      cue_before = loop.guidance(0).force_D().norm();
      sent_before = device.last.tip_force_D.norm();
    }
    if (t > 0.6 + 1e-9) {
      ASSERT_EQ(loop.guidance(0).force_D().norm(), 0.0) << t;  // from the fault's first tick
    }
    if (t > 0.6 + 0.05 + 2e-3 && t < 0.7) zero_within_ramp = zero_within_ramp || device.last.tip_force_D.norm() == 0;
  }
  EXPECT_NEAR(cue_before, 1.0, 1e-9);
  EXPECT_GT(sent_before, 0.9);
  EXPECT_TRUE(zero_within_ramp);
  EXPECT_EQ(device.last.tip_force_D.norm(), 0.0);
}

TEST(RealtimeGuidance, ARecordingMadeWithGuidanceReplaysToTheSameForcesBitForBit) {
  const engine::Scene scene = hanging_scene();
  const std::string path = temp_path("guided.lkrec");
  const auto reference = offset_reference(Vec3(0.004, -0.003, 0));
  const std::uint64_t recorded_hash = record_lift(scene, path, guided(reference, 200, 2));
  hw::ReplayDevice replay(path, "left");
  replay.open();
  engine::RealtimeLoop again(scene, {mount_above_end()}, {&replay}, guided(reference, 200, 2));
  int ticks = 0;
  bool felt_cue = false;
  for (bool more = true; more && again.time() < 0.9 - 1e-9;) {
    more = again.tick();
    const hw::ForceCommand recorded = replay.recorded_force();
    ASSERT_EQ(again.force_sent(0).tip_force_D, recorded.tip_force_D) << again.time();
    felt_cue = felt_cue || again.guidance(0).force_D().norm() > 0.5;
    ++ticks;
  }
  EXPECT_GT(ticks, 800);
  EXPECT_TRUE(felt_cue);
  EXPECT_EQ(again.state_hash(), recorded_hash);
  std::filesystem::remove(path);
}

namespace {

// The tension warning (issue 31) through the loop: the thread of hanging_scene (3-0 nylon, 31 N
// breaking load) pinned at x = 0, its end grasped by a tool coming along +x from a trocar at
// x = 0.30 (the mount turns D's trocar axis, -z_D, onto -x), drawn out until the most loaded link
// carries more than 80% of the breaking load, held, then let back below 75%.
engine::InstrumentMount mount_beyond_end() {
  engine::InstrumentMount m;
  m.name = "left";
  m.pivot_world = Vec3(0.30, 0, 0);
  m.R_world_D = Eigen::AngleAxisd(std::numbers::pi / 2, Vec3::UnitY()).toRotationMatrix();  // z_D onto +x
  return m;
}

// The jaws' centre starts on the end (tip at x = 0.1575, the centre 7.5 mm beyond it along the
// tool); the tool then backs out of its trocar: the hand draws the thread along +x.
std::string pull_script(double draw_m) {
  char text[1024];
  std::snprintf(text, sizeof text, R"({"keyframes": [
    {"t": 0.0, "trocar": {"direction": [0, 0, -1], "depth": 0.1425}, "jaw": 1.0},
    {"t": 0.02, "trocar": {"direction": [0, 0, -1], "depth": 0.1425}, "jaw": 0.0},
    {"t": 1.2, "trocar": {"direction": [0, 0, -1], "depth": %.6f}, "jaw": 0.0},
    {"t": 1.5, "trocar": {"direction": [0, 0, -1], "depth": %.6f}, "jaw": 0.0},
    {"t": 2.0, "trocar": {"direction": [0, 0, -1], "depth": %.6f}, "jaw": 0.0},
    {"t": 2.3, "trocar": {"direction": [0, 0, -1], "depth": %.6f}, "jaw": 0.0}]})",
                0.1425 - draw_m, 0.1425 - draw_m, 0.1425 - 0.5 * draw_m, 0.1425 - 0.5 * draw_m);
  return text;
}
constexpr double kPullDraw_m = 0.125;

}  // namespace

// Past 80% of the breaking load the guided hand feels the warning, exactly its closed form: 0.3 N
// at 100 Hz along the shaft from the crossing's tick, on through the hysteresis, faded linearly
// over 20 ms once the load falls below 75%, then nothing; the force felt is the unguided run's
// plus the cue at every tick. Without guidance nothing, and the physics is the same bit for bit.
TEST(RealtimeGuidance, ASuturePulledPastEightyPercentOfItsBreakingLoadBuzzesUntilItFallsBelowSeventyFive) {
  const engine::Scene scene = hanging_scene();
  const std::string script = pull_script(kPullDraw_m);
  hw::ScriptedDevice plain_device(hw::parse_trajectory(script, "pull"));
  hw::ScriptedDevice guided_device(hw::parse_trajectory(script, "pull"));
  hw::ScriptedDevice reference_device(hw::parse_trajectory(script, "pull"));
  reference_device.open();
  auto reference = std::make_shared<const hw::ReferencePath>(hw::reference_from_device(reference_device, 1e-3, 3.0, "pull"));
  engine::RealtimeLoop plain(scene, {mount_beyond_end()}, {&plain_device});
  engine::RealtimeLoop cued(scene, {mount_beyond_end()}, {&guided_device}, guided(reference, 0, 0));
  const hw::CueGains gains;
  const Vec3 towards_hand_D(0, 0, 1);  // against the shaft's direction (0, 0, -1) in D
  std::int64_t on_tick = -1, off_tick = -1, in_hysteresis = 0;
  double peak_ratio = 0, peak = 0;
  for (std::int64_t k = 0; plain.time() < 2.3 - 1e-9; ++k) {
    plain.tick();
    cued.tick();
    const double ratio = cued.tension_ratio();
    ASSERT_EQ(ratio, plain.tension_ratio()) << "the physics felt the cue, tick " << k;
    ASSERT_LT(ratio, 1.0) << "the pull must not tear the suture, tick " << k;
    peak_ratio = std::max(peak_ratio, ratio);
    if (on_tick < 0 && ratio >= gains.warn_fraction) on_tick = k;
    if (on_tick >= 0 && off_tick < 0 && ratio < gains.release_fraction) off_tick = k;
    if (on_tick >= 0 && off_tick < 0 && ratio < gains.warn_fraction) ++in_hysteresis;
    ASSERT_EQ(plain.cues(0).force_D().norm(), 0.0) << "a cue without guidance, tick " << k;
    const Vec3 cue = cued.cues(0).force_D();
    ASSERT_NEAR((cued.force_sent(0).tip_force_D - (plain.force_sent(0).tip_force_D + cue)).norm(), 0.0, 1e-9) << k;
    if (k < 100) continue;  // the grasp's detent (40 ms from 20 ms) is over; only the warning is left
    // The closed form: ticks since the crossing n, sampled at the middle of the tick.
    double expected = 0;
    if (on_tick >= 0) {
      const double n = static_cast<double>(k - on_tick) + 0.5;
      const double envelope = off_tick < 0 ? 1.0 : std::max(0.0, 1.0 - static_cast<double>(k - off_tick) / 20.0);
      expected = gains.vibration_N * envelope * std::sin(2 * std::numbers::pi * gains.vibration_Hz * n * 1e-3);
    }
    ASSERT_NEAR((cue - expected * towards_hand_D).norm(), 0.0, 1e-12) << "tick " << k << " on " << on_tick << " off " << off_tick;
    if (off_tick >= 0 && k >= off_tick + 20) {
      ASSERT_EQ(cue.norm(), 0.0) << "tick " << k << ": 20 ms after the release the warning is over";
    }
    peak = std::max(peak, cue.norm());
  }
  ASSERT_GT(on_tick, 100) << "the pull never reached 80% of the breaking load (peak " << peak_ratio << ")";
  ASSERT_GT(off_tick, on_tick + 100) << "the warning should last; peak " << peak_ratio;
  EXPECT_GT(peak, 0.99 * gains.vibration_N);
  EXPECT_LE(peak, gains.vibration_N);
  EXPECT_GT(in_hysteresis, 20) << "ticks between 75% and 80% with the warning still on";
  EXPECT_EQ(cued.cues(0).stats().warnings, 1u) << "the hysteresis keeps one warning";
  EXPECT_EQ(cued.cues(0).stats().warning_ticks, static_cast<std::uint64_t>(off_tick - on_tick + 20));
  EXPECT_EQ(cued.state_hash(), plain.state_hash());
}

// A fault during the warning: the cue is zero from the fault's first tick and the force sent ramps
// to zero; the sum never needed the cue to get there.
TEST(RealtimeGuidance, TheTensionWarningIsZeroAtOnceOnAFault) {
  const engine::Scene scene = hanging_scene();
  const std::string script = pull_script(kPullDraw_m);
  const double fault_from = 1.3, fault_to = 1.45;  // while the thread is held past 80%
  FaultyDevice device(hw::parse_trajectory(script, "pull"), FaultyDevice::Fault::NaN, fault_from, fault_to);
  hw::ScriptedDevice reference_device(hw::parse_trajectory(script, "pull"));
  reference_device.open();
  auto reference = std::make_shared<const hw::ReferencePath>(hw::reference_from_device(reference_device, 1e-3, 3.0, "pull"));
  engine::RealtimeLoop loop(scene, {mount_beyond_end()}, {&device}, guided(reference, 0, 0));
  bool warned_before = false, zero_within_ramp = false;
  while (loop.time() < fault_to - 1e-9) {
    const double read_at = loop.time();  // the tick's samples are read at this time
    loop.tick();
    if (read_at < fault_from - 1e-9) {
      warned_before = warned_before || loop.cues(0).warning();
      continue;
    }
    ASSERT_EQ(loop.cues(0).force_D().norm(), 0.0) << read_at;
    ASSERT_FALSE(loop.cues(0).warning()) << read_at;
    if (read_at > fault_from + 0.05 + 2e-3) zero_within_ramp = zero_within_ramp || device.last.tip_force_D.norm() == 0;
  }
  EXPECT_TRUE(warned_before) << "the pull reached the warning before the fault";
  EXPECT_GE(loop.tension_ratio(), hw::CueGains{}.warn_fraction) << "the held pose keeps the load: only the fault zeroes the cue";
  EXPECT_TRUE(zero_within_ramp);
  EXPECT_EQ(device.last.tip_force_D.norm(), 0.0);
}
