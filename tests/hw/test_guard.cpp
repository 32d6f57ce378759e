// Sample guard and force shaping: every injected fault ends with zero force and an event; the
// force never leaves the device's limits; the rate limit holds; the per-tick path never allocates.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/guard.hpp>
#include <lapknot/hw/scripted.hpp>

#include "allocation_counter.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>

// Counting global operator new for the allocation test (applies to the whole test_hw binary, but
// only counts while armed).
namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<long> g_allocations{0};
}  // namespace

// new and delete are replaced together (malloc/free), so they match; GCC cannot see that across
// the replacement and warns, hence the pragma.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t size) {
  if (g_count_allocations.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

void lapknot::hw::test::count_allocations(bool on) {
  if (on) g_allocations = 0;
  g_count_allocations = on;
}
long lapknot::hw::test::allocation_count() { return g_allocations.load(); }

namespace lapknot::hw {
namespace {

const std::string kCircle = std::string(LAPKNOT_SOURCE_DIR) + "/data/trajectories/circle.json";
constexpr double kDt = 1e-3;

enum class Injection { nan, jump, stall, disconnect };

// One instrument's loop: scripted device -> fault injection -> guard -> force shaping.
struct LoopResult {
  int events = 0;
  SampleFault first_event = SampleFault::none;
  int onset_tick = -1;          // first tick whose verdict had a fault
  int zero_force_tick = -1;     // first tick at or after onset with exactly zero output
  bool pose_held = true;        // on every bad tick the guarded sample equals the last good one
  bool force_finite = true;
  int ended_tick = -1;
};

LoopResult run_with_injection(Injection injection, int inject_at, int inject_ticks, const ForceOutputConfig& force_config = {}) {
  ScriptedDevice device(load_trajectory(kCircle));
  SampleGuard guard(device.limits());
  ForceOutput output(device.limits(), force_config);
  LoopResult result;
  DeviceSample previous_good;
  for (int tick = 0; tick < 1500; ++tick) {
    const double t = tick * kDt;
    DeviceSample sample;
    ReadStatus status = device.read(t, sample);
    const bool injecting = tick >= inject_at && tick < inject_at + inject_ticks;
    if (injecting) {
      switch (injection) {
        case Injection::nan: sample.insertion_depth_m = std::numeric_limits<double>::quiet_NaN(); break;
        case Injection::jump: sample.insertion_depth_m += 0.05; break;  // 5 cm in 1 ms = 50 m/s
        case Injection::stall: sample = previous_good; status = tick % 2 ? ReadStatus::no_data : ReadStatus::ok; break;
        case Injection::disconnect: status = ReadStatus::disconnected; break;
      }
    }
    const GuardVerdict verdict = guard.check(status, sample, t);
    if (verdict.fault == SampleFault::none && !injecting) previous_good = sample;
    if (verdict.fault != SampleFault::none) {
      if (result.onset_tick < 0) result.onset_tick = tick;
      result.pose_held = result.pose_held && sample.timestamp_s == guard.last_good().timestamp_s &&
                         sample.insertion_depth_m == guard.last_good().insertion_depth_m;
    }
    if (verdict.fault_began) {
      if (result.events++ == 0) result.first_event = verdict.fault;
    }
    if (verdict.fault_ended) result.ended_tick = tick;
    // A steady 20 N push along x: the output sits at 20 N until the fault.
    ForceCommand desired;
    desired.tip_force_D = Eigen::Vector3d(20.0, 0.0, 0.0);
    desired.roll_torque_Nm = 0.1;
    const ForceCommand& out = output.shape(desired, verdict.fault_active, kDt);
    result.force_finite = result.force_finite && out.tip_force_D.allFinite() && std::isfinite(out.roll_torque_Nm);
    if (result.onset_tick >= 0 && result.zero_force_tick < 0 && out.tip_force_D.isZero(0.0) && out.roll_torque_Nm == 0.0) {
      result.zero_force_tick = tick;
    }
    if (result.zero_force_tick >= 0 && verdict.fault_active) {
      EXPECT_TRUE(out.tip_force_D.isZero(0.0)) << "force came back during the fault at tick " << tick;
    }
  }
  return result;
}

void expect_fault_handled(const LoopResult& r, SampleFault kind, int detect_by_tick) {
  EXPECT_EQ(r.first_event, kind) << to_string(r.first_event);
  EXPECT_GE(r.events, 1);
  ASSERT_GE(r.onset_tick, 0);
  EXPECT_LE(r.onset_tick, detect_by_tick);
  // The ramp takes fault_ramp_time_s = 50 ms = 50 ticks; one more tick absorbs rounding of the
  // last step.
  ASSERT_GE(r.zero_force_tick, 0) << "force never reached zero";
  EXPECT_LE(r.zero_force_tick - r.onset_tick, 51);
  EXPECT_TRUE(r.pose_held);
  EXPECT_TRUE(r.force_finite);
  EXPECT_GT(r.ended_tick, r.onset_tick) << "the fault must end once good samples return";
}

TEST(SampleGuard, NanSampleRampsForceToZeroAndReports) {
  expect_fault_handled(run_with_injection(Injection::nan, 500, 1), SampleFault::not_finite, 500);
}

TEST(SampleGuard, JumpRampsForceToZeroAndReports) {
  expect_fault_handled(run_with_injection(Injection::jump, 500, 3), SampleFault::jump, 500);
}

TEST(SampleGuard, StallRampsForceToZeroAndReports) {
  // stale_after_s = 50 ms: detected 50-51 ticks after the timestamps stop.
  expect_fault_handled(run_with_injection(Injection::stall, 500, 200), SampleFault::stale, 552);
}

TEST(SampleGuard, DisconnectRampsForceToZeroAndReports) {
  expect_fault_handled(run_with_injection(Injection::disconnect, 500, 100), SampleFault::disconnected, 500);
}

TEST(SampleGuard, OutOfWorkspaceIsAFault) {
  SampleGuard guard(DeviceLimits{});
  DeviceSample s;
  s.insertion_depth_m = 0.5;  // range ends at 0.32 m
  EXPECT_EQ(guard.check(ReadStatus::ok, s, 0.0).fault, SampleFault::out_of_workspace);
  s = DeviceSample{};
  s.direction_D = Eigen::Vector3d(1, 0, 0);  // 90 degrees off the axis, the cone is 1.2 rad
  s.timestamp_s = 0.001;
  EXPECT_EQ(guard.check(ReadStatus::ok, s, 0.001).fault, SampleFault::out_of_workspace);
}

// Found by `lapknot fuzz recording`: a replayed jaw of 2.0 passed the guard and the instrument
// model threw out of the loop. Past 0.05 outside [0, 1] it is a fault; nearer, it is clamped.
TEST(SampleGuard, JawOpeningOutsideItsRangeIsAFaultOrClamped) {
  for (const double jaw : {-1.0, -0.06, 1.06, 2.0, 1e308}) {
    SampleGuard guard(DeviceLimits{});
    DeviceSample s;
    s.jaw_opening = jaw;
    EXPECT_EQ(guard.check(ReadStatus::ok, s, 0.0).fault, SampleFault::out_of_workspace) << jaw;
    EXPECT_EQ(s.jaw_opening, DeviceSample{}.jaw_opening) << "the last good sample is held";
  }
  for (const auto& [jaw, used] : {std::pair{-0.04, 0.0}, std::pair{1.04, 1.0}, std::pair{0.3, 0.3}}) {
    SampleGuard guard(DeviceLimits{});
    DeviceSample s;
    s.jaw_opening = jaw;
    EXPECT_EQ(guard.check(ReadStatus::ok, s, 0.0).fault, SampleFault::none) << jaw;
    EXPECT_EQ(s.jaw_opening, used);
    EXPECT_EQ(guard.last_good().jaw_opening, used);
  }
}

TEST(SampleGuard, ShortGapsAndRepeatedEndSamplesAreNotFaults) {
  SampleGuard guard(DeviceLimits{});
  DeviceSample s;
  EXPECT_EQ(guard.check(ReadStatus::ok, s, 0.0).fault, SampleFault::none);
  for (int tick = 1; tick < 40; ++tick) EXPECT_EQ(guard.check(ReadStatus::no_data, s, tick * kDt).fault, SampleFault::none);
  // A finished script repeats its last sample (same timestamp) forever: not stale.
  for (int tick = 40; tick < 400; ++tick) EXPECT_EQ(guard.check(ReadStatus::end_of_stream, s, tick * kDt).fault, SampleFault::none);
  EXPECT_EQ(guard.bad_sample_count(), 0u);
}

TEST(SampleGuard, FaultEndsAfterTheConfiguredNumberOfGoodSamples) {
  SampleGuardConfig config;
  config.recover_after_good_samples = 5;
  SampleGuard guard(DeviceLimits{}, config);
  DeviceSample s;
  guard.check(ReadStatus::ok, s, 0.0);
  EXPECT_TRUE(guard.check(ReadStatus::fault, s, 0.001).fault_began);
  for (int i = 0; i < 5; ++i) {
    s.timestamp_s = 0.002 + i * kDt;
    const GuardVerdict v = guard.check(ReadStatus::ok, s, s.timestamp_s);
    EXPECT_EQ(v.fault, SampleFault::none);
    EXPECT_EQ(v.fault_ended, i == 4) << i;
    EXPECT_EQ(v.fault_active, i < 4) << i;
  }
}

TEST(ClampToLimits, BoxThenBall) {
  DeviceLimits limits;  // 30 N per axis and in norm
  ForceCommand c;
  c.tip_force_D = Eigen::Vector3d(40, 0, -5);
  EXPECT_EQ(clamp_to_limits(c, limits).tip_force_D, Eigen::Vector3d(30, 0, -5) * (30.0 / std::sqrt(925.0)));
  c.tip_force_D = Eigen::Vector3d(25, 25, 0);
  const Eigen::Vector3d clamped = clamp_to_limits(c, limits).tip_force_D;
  EXPECT_NEAR(clamped.x(), 30.0 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(clamped.norm(), 30.0, 1e-12);
  c.roll_torque_Nm = -1.0;
  EXPECT_EQ(clamp_to_limits(c, limits).roll_torque_Nm, -limits.max_roll_torque_Nm);
}

// Issue 28.6: a NaN or huge force limit from a driver switched the clamp off (a pull sent 66 N).
TEST(ForceOutput, ForceLimitsFromDataCanNeverSwitchTheClampOff) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const double bad : {nan, 1e308, std::numeric_limits<double>::infinity(), -1.0, 30.5}) {
    for (double DeviceLimits::*field : {&DeviceLimits::max_force_per_axis_N, &DeviceLimits::max_force_norm_N,
                                        &DeviceLimits::max_roll_torque_Nm}) {
      DeviceLimits limits;
      limits.*field = bad;
      // Refused where limits enter: a device's or a recording's limits are checked before use.
      EXPECT_THROW(ForceOutput{limits}, InputError) << bad;
      // And the clamp itself never lets more than the safe maximum through.
      ForceCommand pull;
      pull.tip_force_D = Eigen::Vector3d(66.0, 0.0, 0.0);
      pull.roll_torque_Nm = 5.0;
      const ForceCommand clamped = clamp_to_limits(pull, limits);
      EXPECT_LE(clamped.tip_force_D.norm(), kSafeMaxForceN) << bad;
      EXPECT_LE(std::abs(clamped.roll_torque_Nm), kSafeMaxRollTorqueNm) << bad;
      EXPECT_TRUE(clamped.tip_force_D.allFinite());
    }
  }
  DeviceLimits tracker;  // a tracker with no force feedback: zero limits are allowed
  tracker.max_force_per_axis_N = tracker.max_force_norm_N = tracker.max_roll_torque_Nm = 0.0;
  EXPECT_NO_THROW(ForceOutput{tracker});
  try {
    DeviceLimits limits;
    limits.max_force_norm_N = nan;
    validate_force_limits(limits, "xitact:0");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "xitact:0");
    EXPECT_EQ(e.field(), "max_force_norm_N");
    EXPECT_NE(std::string(e.what()).find("from 0 to 30"), std::string::npos) << e.what();
  }
}

TEST(ForceOutput, NeverExceedsLimitsAndRespectsTheRateUnderRandomInput) {
  DeviceLimits limits;
  limits.max_force_per_axis_N = 8.0;  // box tighter than the ball: both constraints bind
  limits.max_force_norm_N = 10.0;
  limits.max_roll_torque_Nm = 0.05;
  ForceOutputConfig config;
  ForceOutput output(limits, config);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> big(-200.0, 200.0), dt(1e-4, 2e-3), unit(0.0, 1.0);
  ForceCommand previous;
  for (int i = 0; i < 100000; ++i) {
    ForceCommand desired;
    desired.tip_force_D = Eigen::Vector3d(big(rng), big(rng), big(rng)) * (unit(rng) < 0.5 ? 0.05 : 1.0);
    desired.roll_torque_Nm = big(rng) * 1e-3;
    if (unit(rng) < 0.01) desired.tip_force_D[i % 3] = std::numeric_limits<double>::quiet_NaN();
    if (unit(rng) < 0.005) desired.roll_torque_Nm = std::numeric_limits<double>::infinity();
    const bool fault = unit(rng) < 0.02;
    const double step = dt(rng);
    const ForceCommand& out = output.shape(desired, fault, step);
    ASSERT_TRUE(out.tip_force_D.allFinite() && std::isfinite(out.roll_torque_Nm)) << i;
    // 1e-12 relative: the norm scaling and the rate step each round once.
    ASSERT_LE(out.tip_force_D.cwiseAbs().maxCoeff(), limits.max_force_per_axis_N * (1 + 1e-12)) << i;
    ASSERT_LE(out.tip_force_D.norm(), limits.max_force_norm_N * (1 + 1e-12)) << i;
    ASSERT_LE(std::abs(out.roll_torque_Nm), limits.max_roll_torque_Nm * (1 + 1e-12)) << i;
    const bool shaped_normally = !fault && desired.tip_force_D.allFinite() && std::isfinite(desired.roll_torque_Nm);
    if (shaped_normally) {
      ASSERT_LE((out.tip_force_D - previous.tip_force_D).norm(), config.max_force_rate_N_per_s * step * (1 + 1e-9) + 1e-12) << i;
      ASSERT_LE(std::abs(out.roll_torque_Nm - previous.roll_torque_Nm), config.max_torque_rate_Nm_per_s * step * (1 + 1e-9) + 1e-15);
    } else {
      // Ramping down never pushes harder.
      ASSERT_LE(out.tip_force_D.norm(), previous.tip_force_D.norm() + 1e-12) << i;
    }
    previous = out;
  }
  EXPECT_GT(output.clamped_count(), 0u);
  EXPECT_GT(output.non_finite_count(), 0u);
}

TEST(ForceOutput, RampsToZeroWithinTheConfiguredTime) {
  ForceOutputConfig config;
  config.fault_ramp_time_s = 0.02;
  ForceOutput output(DeviceLimits{}, config);
  ForceCommand desired;
  desired.tip_force_D = Eigen::Vector3d(0, 25, 0);
  for (int i = 0; i < 100; ++i) output.shape(desired, false, kDt);
  ASSERT_NEAR(output.output().tip_force_D.y(), 25.0, 1e-12);  // reached through the rate limit
  int ticks = 0;
  while (!output.output().tip_force_D.isZero(0.0) && ticks < 1000) {
    output.shape(desired, true, kDt);
    ++ticks;
  }
  // Linear ramp 25 N / 20 ms: 20 ticks, maybe 21 with rounding in the last step.
  EXPECT_GE(ticks, 20);
  EXPECT_LE(ticks, 21);
  // After the fault the force comes back no faster than the rate limit.
  output.shape(desired, false, kDt);
  EXPECT_NEAR(output.output().tip_force_D.norm(), config.max_force_rate_N_per_s * kDt, 1e-12);
}

TEST(GuardAndForceOutput, PerTickPathDoesNotAllocate) {
  ScriptedDevice device(load_trajectory(kCircle));
  SampleGuard guard(device.limits());
  ForceOutput output(device.limits());
  DeviceSample sample;
  ForceCommand desired;
  desired.tip_force_D = Eigen::Vector3d(1, 2, 3);
  test::count_allocations(true);
  for (int tick = 0; tick < 3000; ++tick) {
    const ReadStatus status = device.read(tick * kDt, sample);
    if (tick == 1200) sample.roll_rad = std::numeric_limits<double>::quiet_NaN();
    const GuardVerdict verdict = guard.check(status, sample, tick * kDt);
    device.write(output.shape(desired, verdict.fault_active, kDt));
  }
  test::count_allocations(false);
  EXPECT_EQ(test::allocation_count(), 0);
  EXPECT_EQ(guard.bad_sample_count(), 1u);  // the control: the NaN went through the guard
}

}  // namespace
}  // namespace lapknot::hw
