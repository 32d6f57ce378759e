// Per-sample plausibility checks and force shaping (design in guard.hpp).
#include <lapknot/common/error.hpp>
#include <lapknot/hw/guard.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

namespace lapknot::hw {

std::string_view to_string(SampleFault fault) {
  switch (fault) {
    case SampleFault::none: return "none";
    case SampleFault::not_finite: return "not_finite";
    case SampleFault::jump: return "jump";
    case SampleFault::stale: return "stale";
    case SampleFault::disconnected: return "disconnected";
    case SampleFault::device_fault: return "device_fault";
    case SampleFault::out_of_workspace: return "out_of_workspace";
  }
  return "unknown";
}

namespace {

bool all_finite(const DeviceSample& s) {
  return std::isfinite(s.timestamp_s) && s.direction_D.allFinite() && std::isfinite(s.insertion_depth_m) &&
         std::isfinite(s.roll_rad) && std::isfinite(s.jaw_opening);
}

constexpr double kTwoPi = 6.283185307179586;
// A jaw reading this far outside [0, 1] is a sensor a little off its calibration, used clamped;
// further out it is not a jaw (before, a replayed 2.0 reached the instrument model, which threw).
constexpr double kJawMargin = 0.05;

}  // namespace

SampleGuard::SampleGuard(const DeviceLimits& limits, const SampleGuardConfig& config)
    : limits_(limits), config_(config) {}

SampleFault SampleGuard::classify(ReadStatus status, const DeviceSample& sample, double t_now_s) const {
  const bool stale = t_now_s - last_advance_time_s_ > config_.stale_after_s;
  switch (status) {
    case ReadStatus::disconnected: return SampleFault::disconnected;
    case ReadStatus::fault: return SampleFault::device_fault;
    case ReadStatus::no_data: return stale ? SampleFault::stale : SampleFault::none;
    case ReadStatus::ok:
    case ReadStatus::end_of_stream: break;
  }
  if (!all_finite(sample)) return SampleFault::not_finite;
  const double direction_norm = sample.direction_D.norm();
  const double cos_angle = sample.direction_D.dot(kTrocarAxis_D) / direction_norm;
  if (std::abs(direction_norm - 1.0) > 1e-3 ||
      sample.insertion_depth_m < limits_.min_insertion_m - config_.workspace_margin_m ||
      sample.insertion_depth_m > limits_.max_insertion_m + config_.workspace_margin_m ||
      std::acos(std::clamp(cos_angle, -1.0, 1.0)) > limits_.max_angle_from_axis_rad + config_.workspace_margin_rad ||
      sample.jaw_opening < -kJawMargin || sample.jaw_opening > 1.0 + kJawMargin) {
    return SampleFault::out_of_workspace;
  }
  if (!have_good_) return SampleFault::none;
  const double dt = sample.timestamp_s - last_good_.timestamp_s;
  if (dt <= 0.0) {
    // A repeated sample. The end of a script or recording legitimately repeats forever.
    return status == ReadStatus::end_of_stream || !stale ? SampleFault::none : SampleFault::stale;
  }
  const double tip_step = (tip_position_D(sample) - tip_position_D(last_good_)).norm();
  const double roll_step = std::abs(std::remainder(sample.roll_rad - last_good_.roll_rad, kTwoPi));
  if (tip_step > limits_.max_tip_speed_m_per_s * dt + config_.jump_slack_m ||
      roll_step > limits_.max_roll_speed_rad_per_s * dt + 0.05) {
    return SampleFault::jump;
  }
  return SampleFault::none;
}

GuardVerdict SampleGuard::check(ReadStatus status, DeviceSample& sample, double t_now_s) {
  if (!clock_started_) {
    clock_started_ = true;
    last_advance_time_s_ = t_now_s;
  }
  GuardVerdict verdict;
  verdict.fault = classify(status, sample, t_now_s);
  const bool new_sample = (status == ReadStatus::ok || status == ReadStatus::end_of_stream) &&
                          (!have_good_ || sample.timestamp_s > last_good_.timestamp_s);
  if (verdict.fault == SampleFault::none && new_sample) {
    sample.jaw_opening = std::clamp(sample.jaw_opening, 0.0, 1.0);  // within kJawMargin: a calibration offset
    last_good_ = sample;
    have_good_ = true;
    last_advance_time_s_ = t_now_s;
  } else {
    sample = last_good_;
  }
  if (verdict.fault != SampleFault::none) {
    ++bad_samples_;
    good_streak_ = 0;
    verdict.fault_began = verdict.fault != active_fault_;
    active_fault_ = verdict.fault;
  } else if (active_fault_ != SampleFault::none && ++good_streak_ >= config_.recover_after_good_samples) {
    active_fault_ = SampleFault::none;
    verdict.fault_ended = true;
  }
  verdict.fault_active = active_fault_ != SampleFault::none;
  return verdict;
}

namespace {
struct ForceLimitField {
  double DeviceLimits::*field;
  const char* name;
  double safe_max;
};
constexpr std::array<ForceLimitField, 3> kForceLimitFields = {{
    {&DeviceLimits::max_force_per_axis_N, "max_force_per_axis_N", kSafeMaxForceN},
    {&DeviceLimits::max_force_norm_N, "max_force_norm_N", kSafeMaxForceN},
    {&DeviceLimits::max_roll_torque_Nm, "max_roll_torque_Nm", kSafeMaxRollTorqueNm},
}};

// A limit as the clamp uses it: NaN or negative is no force at all, more than safe is safe.
double safe_limit(double limit, double safe_max) { return limit >= 0.0 ? std::min(limit, safe_max) : 0.0; }
}  // namespace

void validate_force_limits(const DeviceLimits& limits, const std::string& source) {
  for (const ForceLimitField& f : kForceLimitFields) {
    const double value = limits.*(f.field);
    if (!(value >= 0.0 && value <= f.safe_max)) {  // false for NaN
      char allowed[96];
      std::snprintf(allowed, sizeof allowed, "is %g; allowed: a number from 0 to %g (the safe maximum)", value, f.safe_max);
      throw InputError(source, f.name, allowed);
    }
  }
}

ForceCommand clamp_to_limits(const ForceCommand& command, const DeviceLimits& limits) {
  ForceCommand out;
  const double axis = safe_limit(limits.max_force_per_axis_N, kSafeMaxForceN);
  const double ball = safe_limit(limits.max_force_norm_N, kSafeMaxForceN);
  const double torque = safe_limit(limits.max_roll_torque_Nm, kSafeMaxRollTorqueNm);
  out.tip_force_D = command.tip_force_D.cwiseMax(-axis).cwiseMin(axis);
  const double norm = out.tip_force_D.norm();
  // The box and the ball are both convex and contain 0: scaling towards 0 keeps the box.
  if (norm > ball) out.tip_force_D *= ball / norm;
  out.roll_torque_Nm = std::clamp(command.roll_torque_Nm, -torque, torque);
  return out;
}

ForceOutput::ForceOutput(const DeviceLimits& limits, const ForceOutputConfig& config)
    : limits_(limits), config_(config) {
  validate_force_limits(limits, "device limits");
}

const ForceCommand& ForceOutput::shape(const ForceCommand& desired, bool fault, double dt_s) {
  const bool finite = desired.tip_force_D.allFinite() && std::isfinite(desired.roll_torque_Nm);
  if (!finite) ++non_finite_;
  // Once started, a ramp runs to zero even if the fault clears first: every fault ends at zero
  // force, and the force then returns through the rate limit.
  if (ramping_ && !fault && finite && output_.tip_force_D.isZero(0.0) && output_.roll_torque_Nm == 0.0) ramping_ = false;
  if (fault || !finite || ramping_) {
    if (!ramping_) {
      ramping_ = true;
      const double ramp_time = std::max(config_.fault_ramp_time_s, 1e-9);
      ramp_force_step_N_per_s_ = output_.tip_force_D.norm() / ramp_time;
      ramp_torque_step_Nm_per_s_ = std::abs(output_.roll_torque_Nm) / ramp_time;
    }
    const double force_norm = output_.tip_force_D.norm();
    const double force_step = ramp_force_step_N_per_s_ * dt_s;
    output_.tip_force_D = force_norm <= force_step ? Eigen::Vector3d::Zero()
                                                   : Eigen::Vector3d(output_.tip_force_D * (1.0 - force_step / force_norm));
    const double torque_step = ramp_torque_step_Nm_per_s_ * dt_s;
    output_.roll_torque_Nm = std::abs(output_.roll_torque_Nm) <= torque_step
                                 ? 0.0
                                 : output_.roll_torque_Nm - std::copysign(torque_step, output_.roll_torque_Nm);
  } else {
    const ForceCommand target = clamp_to_limits(desired, limits_);
    if (target.tip_force_D != desired.tip_force_D || target.roll_torque_Nm != desired.roll_torque_Nm) ++clamped_;
    // The step runs along the segment output -> target; both ends lie in the convex limit set.
    Eigen::Vector3d delta = target.tip_force_D - output_.tip_force_D;
    const double max_step = config_.max_force_rate_N_per_s * dt_s;
    const double delta_norm = delta.norm();
    if (delta_norm > max_step) delta *= max_step / delta_norm;
    output_.tip_force_D += delta;
    const double max_torque_step = config_.max_torque_rate_Nm_per_s * dt_s;
    output_.roll_torque_Nm += std::clamp(target.roll_torque_Nm - output_.roll_torque_Nm, -max_torque_step, max_torque_step);
  }
  if (!output_.tip_force_D.allFinite() || !std::isfinite(output_.roll_torque_Nm)) output_ = ForceCommand{};  // dt was NaN
  return output_;
}

}  // namespace lapknot::hw
