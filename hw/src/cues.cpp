#include "lapknot/hw/cues.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "lapknot/common/error.hpp"
#include "safe_range.hpp"

namespace lapknot::hw {

namespace {
std::int64_t ticks_of(double seconds, double dt) { return std::max<std::int64_t>(1, std::llround(seconds / dt)); }
}  // namespace

void validate_cue_gains(const CueGains& gains, double dt, const std::string& source, const std::string& field_prefix) {
  detail::check_safe_range(gains.detent_N, 0, kCueMaxAmplitudeN, "N", source, field_prefix + "detent_N");
  detail::check_safe_range(gains.detent_s, 0.005, 0.2, "s", source, field_prefix + "detent_s");
  detail::check_safe_range(gains.vibration_N, 0, kCueMaxAmplitudeN, "N", source, field_prefix + "vibration_N");
  detail::check_safe_range(gains.vibration_Hz, 10, std::min(250.0, 0.25 / dt), "Hz", source, field_prefix + "vibration_Hz");
  detail::check_safe_range(gains.warn_fraction, 0.1, 1, "", source, field_prefix + "warn_fraction");
  detail::check_safe_range(gains.release_fraction, 0.1, gains.warn_fraction, "", source, field_prefix + "release_fraction");
  detail::check_safe_range(gains.fade_s, 0.001, 0.2, "s", source, field_prefix + "fade_s");
  detail::check_safe_range(gains.square_N, 0, kCueMaxAmplitudeN, "N", source, field_prefix + "square_N");
  detail::check_safe_range(gains.square_s, 0.015, 0.3, "s", source, field_prefix + "square_s");
}

EventCues::EventCues(const CueGains& gains, double dt)
    : gains_(gains), dt_(dt), detent_ticks_(ticks_of(gains.detent_s, dt)), fade_ticks_(ticks_of(gains.fade_s, dt)),
      tap_ticks_(ticks_of(gains.square_s / 3, dt)) {}

const Eigen::Vector3d& EventCues::update(bool grasped, double tension_ratio, const Eigen::Vector3d& shaft_D, double level,
                                         bool fault) {
  force_D_.setZero();
  if (!gains_.enabled) return force_D_;
  if (fault) {
    // Zero at once, and nothing left to resume: a cue after a fault would be a surprise.
    detent_tick_ = vibration_tick_ = square_tick_ = -1;
    square_pending_ = false;
    warning_ = false;
    fade_left_ = 0;
    return force_D_;
  }
  double towards_hand_N = 0;
  if (grasped) {
    detent_tick_ = 0;
    ++stats_.detents;
  }
  if (detent_tick_ >= 0) {
    // A half sine sampled at the middle of each tick: already felt on the grasp's own tick.
    const double phase = (static_cast<double>(detent_tick_) + 0.5) / static_cast<double>(detent_ticks_);
    towards_hand_N += gains_.detent_N * std::sin(std::numbers::pi * phase);
    if (++detent_tick_ >= detent_ticks_) detent_tick_ = -1;
  }
  if (square_pending_) {
    square_pending_ = false;
    square_tick_ = 0;
    ++stats_.squares;
  }
  if (square_tick_ >= 0) {
    // Tap, gap, tap: each a half sine (or nothing) of tap_ticks_, sampled at the tick's middle.
    const std::int64_t part = square_tick_ / tap_ticks_;
    const double phase = (static_cast<double>(square_tick_ % tap_ticks_) + 0.5) / static_cast<double>(tap_ticks_);
    if (part != 1) towards_hand_N += gains_.square_N * std::sin(std::numbers::pi * phase);
    if (++square_tick_ >= 3 * tap_ticks_) square_tick_ = -1;
  }
  // NaN compares false: an unknown load starts no warning and ends a running one.
  const bool over = warning_ ? tension_ratio >= gains_.release_fraction : tension_ratio >= gains_.warn_fraction;
  if (over && !warning_) {
    ++stats_.warnings;
    if (vibration_tick_ < 0) vibration_tick_ = 0;
  }
  if (!over && warning_) fade_left_ = fade_ticks_;
  warning_ = over;
  if (vibration_tick_ >= 0) {
    const double envelope = warning_ ? 1.0 : static_cast<double>(fade_left_) / static_cast<double>(fade_ticks_);
    const double t = (static_cast<double>(vibration_tick_) + 0.5) * dt_;
    towards_hand_N += gains_.vibration_N * envelope * std::sin(2 * std::numbers::pi * gains_.vibration_Hz * t);
    ++vibration_tick_;
    ++stats_.warning_ticks;
    if (!warning_ && --fade_left_ <= 0) vibration_tick_ = -1;
  }
  const double norm = shaft_D.norm();
  const double share = std::clamp(level, 0.0, 1.0);
  if (towards_hand_N == 0 || share == 0 || !(norm > 1e-12)) return force_D_;
  force_D_ = (-share * towards_hand_N / norm) * shaft_D;
  return force_D_;
}

}  // namespace lapknot::hw
