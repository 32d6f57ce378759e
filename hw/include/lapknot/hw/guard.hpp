#pragma once
// The two safety stages the real-time loop runs every tick for every instrument:
//
//   SampleGuard  checks each sample a device returns (non-finite numbers, a jump faster than the
//                device allows, a timestamp that stops advancing, a disconnect or device fault,
//                a pose outside the workspace, a jaw opening more than 0.05 outside [0, 1];
//                one less far outside is clamped into it). On a bad sample it holds the last good pose and
//                reports a fault; the caller records an event when `fault_began` is set.
//   ForceOutput  shapes the force the physics asks for: per-axis and norm clamp to the device's
//                limits, a rate limit (N/s), and a ramp to zero within a set time on any fault.
//                A ramp, once begun, always reaches zero (even if the fault clears sooner); the
//                force then comes back through the rate limit.
//                Its output is always finite and always within the limits.
//
// Both are plain value types, allocation-free and branch-light: the loop calls them at 1 kHz.
// A fault stays "active" until `recover_after_good_samples` good samples in a row, so a flickering
// connection does not pump the force on and off; while active the pose follows the good samples
// (the coupling spring absorbs the step) but the force stays ramped down.
#include <lapknot/hw/device.hpp>

#include <cstdint>
#include <string>
#include <string_view>

namespace lapknot::hw {

enum class SampleFault : std::uint8_t {
  none = 0,
  not_finite = 1,        // NaN or inf in any field
  jump = 2,              // tip or roll moved faster than DeviceLimits allow
  stale = 3,             // no advancing timestamp for longer than stale_after_s
  disconnected = 4,      // the device says it is gone
  device_fault = 5,      // the device reports an error (STATUS, corrupt message)
  out_of_workspace = 6,  // depth or angle outside DeviceLimits (+ margin)
};
std::string_view to_string(SampleFault fault);

struct SampleGuardConfig {
  double stale_after_s = 0.05;               // 50 ticks at 1 kHz without a new sample
  double jump_slack_m = 0.002;               // allowed on top of speed * dt (quantisation, jitter)
  double workspace_margin_m = 0.005;         // tolerance on the insertion range
  double workspace_margin_rad = 0.05;        // tolerance on the cone angle
  int recover_after_good_samples = 20;       // consecutive good samples that end a fault
};

struct GuardVerdict {
  SampleFault fault = SampleFault::none;  // what is wrong with this sample (none: it was used)
  bool fault_active = false;              // the force must ramp to zero this tick
  bool fault_began = false;               // a new fault (or a different kind): record an event
  bool fault_ended = false;               // the fault is over: record an event
};

class SampleGuard {
 public:
  explicit SampleGuard(const DeviceLimits& limits, const SampleGuardConfig& config = {});

  // status and sample are what the device's read() returned at t_now_s. On a bad sample, sample is
  // overwritten with the last good one (with its old timestamp). Before the first good sample the
  // "last good" pose is the DeviceSample default.
  GuardVerdict check(ReadStatus status, DeviceSample& sample, double t_now_s);

  const DeviceSample& last_good() const { return last_good_; }
  bool fault_active() const { return active_fault_ != SampleFault::none; }
  SampleFault active_fault() const { return active_fault_; }
  std::uint64_t bad_sample_count() const { return bad_samples_; }

 private:
  SampleFault classify(ReadStatus status, const DeviceSample& sample, double t_now_s) const;

  DeviceLimits limits_;
  SampleGuardConfig config_;
  DeviceSample last_good_;
  bool have_good_ = false;
  double last_advance_time_s_ = 0.0;  // session time at which the timestamp last advanced
  bool clock_started_ = false;
  SampleFault active_fault_ = SampleFault::none;
  int good_streak_ = 0;
  std::uint64_t bad_samples_ = 0;
};

struct ForceOutputConfig {
  double max_force_rate_N_per_s = 3000.0;    // 3 N per tick at 1 kHz: no felt step, no lag worth noticing
  double max_torque_rate_Nm_per_s = 20.0;
  double fault_ramp_time_s = 0.05;           // from the value at fault onset to zero
};

class ForceOutput {
 public:
  // Throws InputError (validate_force_limits) for limits that would switch the clamp off.
  explicit ForceOutput(const DeviceLimits& limits, const ForceOutputConfig& config = {});

  // desired: what the physics computed; fault: ramp to zero; dt_s: tick length (> 0).
  // A non-finite desired force is treated as a fault for this tick and counted.
  const ForceCommand& shape(const ForceCommand& desired, bool fault, double dt_s);

  const ForceCommand& output() const { return output_; }
  std::uint64_t non_finite_count() const { return non_finite_; }
  std::uint64_t clamped_count() const { return clamped_; }
  void reset() { *this = ForceOutput(limits_, config_); }

 private:
  DeviceLimits limits_;
  ForceOutputConfig config_;
  ForceCommand output_;
  bool ramping_ = false;
  double ramp_force_step_N_per_s_ = 0.0;   // fixed at fault onset: |F| / ramp time
  double ramp_torque_step_Nm_per_s_ = 0.0;
  std::uint64_t non_finite_ = 0;
  std::uint64_t clamped_ = 0;
};

// The most any instrument is ever sent, whatever limits a driver, a recording or a file states:
// the defaults of DeviceLimits (the Xitact IHP's 30 N).
inline constexpr double kSafeMaxForceN = 30.0;
inline constexpr double kSafeMaxRollTorqueNm = 0.2;

// Throws InputError(source, field, ...) unless each force limit (max_force_per_axis_N,
// max_force_norm_N, max_roll_torque_Nm) is finite, >= 0 and at most the safe maximum. 0 is a
// device without force feedback.
void validate_force_limits(const DeviceLimits& limits, const std::string& source);

// Clamps a force command to the device's box (per axis), ball (norm) and torque limits; a limit
// that is not a number from 0 to the safe maximum counts as 0 (no force), or as the maximum when
// larger, so no limit can switch the clamp off.
ForceCommand clamp_to_limits(const ForceCommand& command, const DeviceLimits& limits);

}  // namespace lapknot::hw
