#pragma once
// Guidance forces (haptic cues for learning, issue 31): a spring-damper that pulls the trainee's
// hand towards a reference motion, added to what the hand feels and nothing else.
//
// The reference is a tip path in the device frame D, one sample per tick, taken from any
// deterministic device (an expert's recording, `replay:PATH#left`, or a scripted trajectory). Two
// ways to pick the point the hand is pulled to:
//
//   time_indexed   the reference's point at the same tick: F = k (p_ref - p) + c (v_ref - v). A hand
//                  that is slower than the expert is pulled on in time.
//   nearest_ahead  the nearest reference point within look_ahead_s ahead of the last one chosen
//                  (the cursor never goes back): F = k (p_ref - p) - c v_across, where v_across is
//                  the hand's velocity across the path (along it the hand is free). A slower hand
//                  is guided along the path, not dragged in time. The look-ahead counts the
//                  path's moving samples only: a still stretch (the reference's hand waiting,
//                  slower than kGuidanceStillSpeed) is looked across whole, so a cursor at the start
//                  of a pause longer than look_ahead_s still sees where the path goes on.
//
// The cue is scaled by the stage's level (0..1), capped at max_force_N, and is zero at once on any
// fault (device, physics or watchdog). The real-time loop adds it to the coupling force before
// ForceOutput, so the sum is clamped to the device's limits, rate-limited and ramped down on a
// fault like any force. It never reaches the physics: the thread's state is the same with or
// without it, bit for bit.
//
// Safe ranges (validate_guidance_gains): stiffness 0-500 N/m (a sixth of the instrument coupling's
// 3000 N/m, well inside what grounded devices render stably at 1 kHz), damping 0-5 N s/m, cap
// 0-5 N (above an expert's suturing peak, 2.6 N, below a novice's, 4.7 N: a cue, not a pull the
// hand must fight), level 0-1, look-ahead 0.01-2 s.
#include <lapknot/hw/device.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace lapknot::hw {

enum class GuidanceMode : std::uint8_t { time_indexed = 0, nearest_ahead = 1 };
std::string_view to_string(GuidanceMode mode);
std::optional<GuidanceMode> guidance_mode_from_string(std::string_view text);

inline constexpr double kGuidanceMaxStiffnessNPerM = 500.0;
inline constexpr double kGuidanceMaxDampingNsPerM = 5.0;
inline constexpr double kGuidanceMaxForceN = 5.0;
inline constexpr double kGuidanceMinLookAheadS = 0.01;
inline constexpr double kGuidanceMaxLookAheadS = 2.0;
inline constexpr double kGuidanceStillSpeed = 1e-3;  // m/s: a reference sample slower than this is still

struct GuidanceGains {
  GuidanceMode mode = GuidanceMode::nearest_ahead;
  double stiffness_N_per_m = 200.0;  // 5 mm off the path: 1 N
  double damping_Ns_per_m = 2.0;
  double max_force_N = 3.0;          // the cue's own cap, before the device's clamp
  double level = 1.0;                // the stage's share of the cue: 1 full, 0.5 half, 0 none
  double look_ahead_s = 0.25;        // nearest_ahead: how far ahead of the cursor the search goes
};

// Throws InputError(source, field_prefix + "stiffness_N_per_m", ...) etc. naming the allowed range
// for any gain that is not a finite number inside its safe range.
void validate_guidance_gains(const GuidanceGains& gains, const std::string& source, const std::string& field_prefix = "");

// A reference tip path in D, one sample per tick from tick 0.
struct ReferencePath {
  double dt = 1e-3;                          // s between samples (the loop's tick)
  std::vector<Eigen::Vector3d> tip_D;        // [sample] m
  std::vector<Eigen::Vector3d> velocity_D;   // [sample] m/s, backward differences (0 at the first), as the loop's hand velocity
  std::string source;                        // the device spec it came from
};

// Reads `device` (open) at t = k dt, k = 0, 1, ..., until it ends or max_duration_s; a sample that
// is not ok or end_of_stream keeps the previous one. Throws InputError(source, "reference", ...)
// when the device gives no usable sample.
ReferencePath reference_from_device(InstrumentDevice& device, double dt, double max_duration_s, const std::string& source);
// From points given directly (tests, the virtual trainee's plan); velocities are computed.
ReferencePath reference_from_points(std::vector<Eigen::Vector3d> tip_D, double dt, std::string source = "points");

struct GuidanceStats {
  std::uint64_t ticks = 0;             // ticks with a reference
  std::uint64_t guided_ticks = 0;      // ticks the cue was on (level > 0, no fault)
  double force_sum_N = 0;              // sum of |F| over guided ticks
  double deviation_sum_m = 0;          // sum over ticks of the distance to the reference point
  double deviation_max_m = 0;
  double time_under_guidance_s(double dt) const { return static_cast<double>(guided_ticks) * dt; }
  double mean_force_N() const { return guided_ticks ? force_sum_N / static_cast<double>(guided_ticks) : 0.0; }
  double mean_deviation_m() const { return ticks ? deviation_sum_m / static_cast<double>(ticks) : 0.0; }
};

// One instrument's guidance. Stateful (the nearest_ahead cursor and the statistics), allocation-
// free per tick, deterministic: the same ticks give the same forces on every run.
class GuidanceField {
 public:
  GuidanceField() = default;  // inactive: no reference, zero force
  GuidanceField(std::shared_ptr<const ReferencePath> path, const GuidanceGains& gains);

  bool active() const { return path_ != nullptr && !path_->tip_D.empty(); }
  // The cue for this tick, in D. tip_D and velocity_D are the hand's (the device's tip after the
  // guard); fault: any fault this tick (the cue is zero and the cursor holds).
  const Eigen::Vector3d& update(std::uint64_t tick, const Eigen::Vector3d& tip_D, const Eigen::Vector3d& velocity_D,
                                bool fault);

  const Eigen::Vector3d& force_D() const { return force_D_; }
  const Eigen::Vector3d& reference_point_D() const { return reference_D_; }
  double deviation_m() const { return deviation_m_; }
  std::size_t cursor() const { return cursor_; }
  const GuidanceStats& stats() const { return stats_; }
  const GuidanceGains& gains() const { return gains_; }

 private:
  std::size_t nearest_ahead(const Eigen::Vector3d& tip_D);

  std::shared_ptr<const ReferencePath> path_;
  GuidanceGains gains_;
  std::size_t cursor_ = 0;
  std::size_t look_ahead_samples_ = 0;
  // nearest_ahead: per cursor, the last sample its search reaches (look_ahead_samples_ moving
  // samples on), computed once with the path.
  std::vector<std::size_t> window_end_;
  Eigen::Vector3d force_D_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d reference_D_ = Eigen::Vector3d::Zero();
  double deviation_m_ = 0;
  GuidanceStats stats_;
};

}  // namespace lapknot::hw
