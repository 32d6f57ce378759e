// Replay serves a recording sample for sample, and guard + force shaping over the replayed stream
// reproduce the recorded forces bit for bit.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/guard.hpp>
#include <lapknot/hw/recording.hpp>
#include <lapknot/hw/replay.hpp>
#include <lapknot/hw/scripted.hpp>

#include <gtest/gtest.h>

#include <bit>
#include <filesystem>

namespace lapknot::hw {
namespace {

namespace fs = std::filesystem;
const std::string kData = std::string(LAPKNOT_SOURCE_DIR) + "/data/trajectories/";
constexpr double kDt = 1e-3;
constexpr int kTicks = 2500;  // past the circle's end (2 s), so end_of_stream is in the stream

std::string temp_path(const std::string& name) {
  return (fs::temp_directory_path() / ("lapknot_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

// A stand-in for the physics: a spring pulling the tip towards a fixed point, so the force
// depends on every sample.
ForceCommand spring_force(const DeviceSample& s) {
  ForceCommand f;
  f.tip_force_D = 400.0 * (Eigen::Vector3d(0.0, 0.0, -0.13) - tip_position_D(s));
  f.roll_torque_Nm = -0.05 * s.roll_rad;
  return f;
}

struct Session {
  std::vector<InstrumentDevice*> devices;
  std::vector<SampleGuard> guards;
  std::vector<ForceOutput> outputs;
};

// The loop the engine runs, minus physics; records when a writer is given, and returns the
// per-tick forces of every instrument.
std::vector<std::vector<ForceCommand>> run(Session& session, RecordingWriter* writer) {
  const std::size_t n = session.devices.size();
  std::vector<std::vector<ForceCommand>> forces(n);
  std::vector<DeviceSample> raw(n), guarded(n);
  std::vector<ReadStatus> statuses(n);
  std::vector<ForceCommand> sent(n);
  for (int tick = 0; tick < kTicks; ++tick) {
    for (std::size_t i = 0; i < n; ++i) {
      statuses[i] = session.devices[i]->read(tick * kDt, raw[i]);
      if (i == 1 && tick >= 700 && tick < 760 && writer) statuses[i] = ReadStatus::disconnected;  // live-only glitch
      guarded[i] = raw[i];
      const GuardVerdict verdict = session.guards[i].check(statuses[i], guarded[i], tick * kDt);
      sent[i] = session.outputs[i].shape(spring_force(guarded[i]), verdict.fault_active, kDt);
      session.devices[i]->write(sent[i]);
      forces[i].push_back(sent[i]);
      if (writer && verdict.fault_began) writer->write_event({std::uint64_t(tick), EventKind::fault, std::uint8_t(i),
                                                               std::uint32_t(verdict.fault), std::string(to_string(verdict.fault))});
    }
    if (writer) writer->write_tick(tick, raw, statuses, sent);
  }
  return forces;
}

bool same_bits(const ForceCommand& a, const ForceCommand& b) {
  for (int k = 0; k < 3; ++k) {
    if (std::bit_cast<std::uint64_t>(a.tip_force_D[k]) != std::bit_cast<std::uint64_t>(b.tip_force_D[k])) return false;
  }
  return std::bit_cast<std::uint64_t>(a.roll_torque_Nm) == std::bit_cast<std::uint64_t>(b.roll_torque_Nm);
}

class ReplayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = temp_path("replay.lkrec");
    // The right device has its own limits (a tighter force): the replay must use them.
    DeviceLimits right_limits;
    right_limits.max_force_norm_N = 3.0;  // the spring asks for 4 N
    ScriptedDevice left(load_trajectory(kData + "circle.json")), right(load_trajectory(kData + "still.json"), right_limits);
    Session live{{&left, &right}, {SampleGuard(left.limits()), SampleGuard(right.limits())},
                 {ForceOutput(left.limits()), ForceOutput(right.limits())}};
    RecordingHeader header;
    header.program_version = "test";
    header.instruments = {{"left", "scripted", left.limits()}, {"right", "scripted", right.limits()}};
    RecordingWriter writer(path_, header);
    live_forces_ = run(live, &writer);
    writer.close();
  }
  void TearDown() override { fs::remove(path_); }
  std::string path_;
  std::vector<std::vector<ForceCommand>> live_forces_;
};

TEST_F(ReplayTest, ServesEverySampleAndStatusInOrderWhateverTheClock) {
  const Recording recording = read_recording(path_);
  ReplayDevice right(path_, "right");
  right.open();
  ASSERT_EQ(recording.samples[1].size(), std::size_t(kTicks));
  int disconnected = 0;
  for (int tick = 0; tick < kTicks; ++tick) {
    DeviceSample sample;
    const ReadStatus status = right.read(1e9 - tick, sample);  // the clock is ignored
    ASSERT_EQ(status, recording.samples[1][tick].status);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(sample.insertion_depth_m),
              std::bit_cast<std::uint64_t>(recording.samples[1][tick].sample.insertion_depth_m));
    ASSERT_TRUE(same_bits(right.recorded_force(), live_forces_[1][tick]));
    disconnected += status == ReadStatus::disconnected;
  }
  EXPECT_EQ(disconnected, 60);
  DeviceSample after;
  EXPECT_EQ(right.read(0.0, after), ReadStatus::end_of_stream);
  EXPECT_EQ(after.timestamp_s, recording.samples[1].back().sample.timestamp_s);
  ASSERT_EQ(recording.events.size(), 1u);
  EXPECT_EQ(recording.events[0].tick, 700u);
  EXPECT_EQ(recording.events[0].text, "disconnected");
}

TEST_F(ReplayTest, GuardAndForceShapingReproduceTheRecordedForcesBitForBit) {
  auto left = make_device("replay:" + path_ + "#left", "--left", "");
  auto right = make_device("replay:" + path_, "--right", "right");  // the default stream is the instrument's name
  Session replay{{left.get(), right.get()}, {SampleGuard(left->limits()), SampleGuard(right->limits())},
                 {ForceOutput(left->limits()), ForceOutput(right->limits())}};
  const auto forces = run(replay, nullptr);
  int differing = 0;
  for (int i = 0; i < 2; ++i) {
    for (int tick = 0; tick < kTicks; ++tick) differing += !same_bits(forces[i][tick], live_forces_[i][tick]);
  }
  EXPECT_EQ(differing, 0);
  // The control: the disconnect really changed the right instrument's force.
  EXPECT_TRUE(live_forces_[1][750].tip_force_D.isZero(0.0));
  EXPECT_FALSE(live_forces_[1][650].tip_force_D.isZero(0.0));
  EXPECT_NEAR(live_forces_[1][650].tip_force_D.norm(), 3.0, 1e-12);  // the right device's own limit bound
  EXPECT_EQ(right->limits().max_force_norm_N, 3.0);
}

TEST_F(ReplayTest, StreamSelectionErrorsListTheInstruments) {
  try {
    ReplayDevice device(path_, "", "--left");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.field(), "--left");
    EXPECT_NE(std::string(error.what()).find("several instruments (left, right)"), std::string::npos) << error.what();
  }
  try {
    ReplayDevice device(path_, "middle", "--left");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("no instrument 'middle'"), std::string::npos) << error.what();
  }
  ReplayDevice by_index(path_, "1");
  EXPECT_EQ(by_index.instrument(), 1u);
  EXPECT_EQ(by_index.kind(), "replay");
}

}  // namespace
}  // namespace lapknot::hw
