#include "lapknot/hw/guidance.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "lapknot/common/error.hpp"
#include "safe_range.hpp"

namespace lapknot::hw {

std::string_view to_string(GuidanceMode mode) {
  return mode == GuidanceMode::time_indexed ? "time_indexed" : "nearest_ahead";
}

std::optional<GuidanceMode> guidance_mode_from_string(std::string_view text) {
  if (text == "time_indexed") return GuidanceMode::time_indexed;
  if (text == "nearest_ahead") return GuidanceMode::nearest_ahead;
  return std::nullopt;
}

void validate_guidance_gains(const GuidanceGains& gains, const std::string& source, const std::string& field_prefix) {
  detail::check_safe_range(gains.stiffness_N_per_m, 0, kGuidanceMaxStiffnessNPerM, "N/m", source, field_prefix + "stiffness_N_per_m");
  detail::check_safe_range(gains.damping_Ns_per_m, 0, kGuidanceMaxDampingNsPerM, "N s/m", source, field_prefix + "damping_Ns_per_m");
  detail::check_safe_range(gains.max_force_N, 0, kGuidanceMaxForceN, "N", source, field_prefix + "max_force_N");
  detail::check_safe_range(gains.level, 0, 1, "", source, field_prefix + "level");
  detail::check_safe_range(gains.look_ahead_s, kGuidanceMinLookAheadS, kGuidanceMaxLookAheadS, "s", source, field_prefix + "look_ahead_s");
}

ReferencePath reference_from_points(std::vector<Eigen::Vector3d> tip_D, double dt, std::string source) {
  ReferencePath path;
  path.dt = dt;
  path.source = std::move(source);
  path.tip_D = std::move(tip_D);
  const std::size_t n = path.tip_D.size();
  // Backward differences, zero at the first sample: the loop measures the hand's velocity so, and
  // a hand on the reference then has its velocity exactly (the damper adds nothing).
  path.velocity_D.assign(n, Eigen::Vector3d::Zero());
  for (std::size_t j = 1; j < n; ++j) path.velocity_D[j] = (path.tip_D[j] - path.tip_D[j - 1]) / dt;
  return path;
}

ReferencePath reference_from_device(InstrumentDevice& device, double dt, double max_duration_s, const std::string& source) {
  std::vector<Eigen::Vector3d> points;
  const auto max_samples = static_cast<std::uint64_t>(std::llround(max_duration_s / dt)) + 1;
  DeviceSample sample;
  bool have = false;
  for (std::uint64_t k = 0; k < max_samples; ++k) {
    const ReadStatus status = device.read(static_cast<double>(k) * dt, sample);
    const bool usable = status == ReadStatus::ok || status == ReadStatus::end_of_stream;
    if (usable) have = true;
    if (!have) continue;  // nothing to hold yet: the path starts at the first usable sample
    const Eigen::Vector3d tip = usable ? tip_position_D(sample) : points.back();
    points.push_back(tip.allFinite() ? tip : (points.empty() ? Eigen::Vector3d::Zero() : points.back()));
    if (status == ReadStatus::end_of_stream) break;
  }
  if (points.empty()) throw InputError(source, "reference", "the device gave no usable sample to guide by");
  return reference_from_points(std::move(points), dt, source);
}

GuidanceField::GuidanceField(std::shared_ptr<const ReferencePath> path, const GuidanceGains& gains)
    : path_(std::move(path)), gains_(gains) {
  const double dt = path_ && path_->dt > 0 ? path_->dt : 1e-3;
  look_ahead_samples_ = static_cast<std::size_t>(std::max(1.0, std::round(gains_.look_ahead_s / dt)));
  if (!active() || gains_.mode != GuidanceMode::nearest_ahead) return;
  // moving[j]: the moving samples in [1, j]; a window ends look_ahead_samples_ of them on.
  const std::size_t n = path_->tip_D.size();
  std::vector<std::size_t> moving(n, 0);
  for (std::size_t j = 1; j < n; ++j) moving[j] = moving[j - 1] + (path_->velocity_D[j].norm() > kGuidanceStillSpeed ? 1 : 0);
  window_end_.assign(n, 0);
  for (std::size_t j = 0, end = 0; j < n; ++j) {
    end = std::max(end, j);
    while (end + 1 < n && moving[end + 1] - moving[j] <= look_ahead_samples_) ++end;
    window_end_[j] = end;
  }
}

std::size_t GuidanceField::nearest_ahead(const Eigen::Vector3d& tip_D) {
  // The nearest point in [cursor, the window's end]; the first of equals, so a hand at rest on a
  // still stretch of the path keeps its cursor (and, the stretch looked across whole, still finds
  // the path when it moves on).
  const std::size_t last = window_end_[cursor_];
  std::size_t best = cursor_;
  double best_distance = (path_->tip_D[cursor_] - tip_D).squaredNorm();
  for (std::size_t j = cursor_ + 1; j <= last; ++j) {
    const double d = (path_->tip_D[j] - tip_D).squaredNorm();
    if (d < best_distance) best = j, best_distance = d;
  }
  return best;
}

const Eigen::Vector3d& GuidanceField::update(std::uint64_t tick, const Eigen::Vector3d& tip_D,
                                             const Eigen::Vector3d& velocity_D, bool fault) {
  force_D_.setZero();
  if (!active()) return force_D_;
  const ReferencePath& path = *path_;
  const std::size_t n = path.tip_D.size();
  Eigen::Vector3d spring_target, damping_term;
  if (gains_.mode == GuidanceMode::time_indexed) {
    const std::size_t j = static_cast<std::size_t>(std::min<std::uint64_t>(tick, n - 1));
    // Past the reference's end the target holds still: its velocity is zero there.
    const Eigen::Vector3d v_ref = tick < n ? path.velocity_D[j] : Eigen::Vector3d::Zero();
    spring_target = path.tip_D[j];
    damping_term = v_ref - velocity_D;
  } else {
    if (!fault) cursor_ = nearest_ahead(tip_D);
    spring_target = path.tip_D[cursor_];
    const Eigen::Vector3d& v_ref = path.velocity_D[cursor_];
    const double speed = v_ref.norm();
    // Along the path the hand is free (no drag in time); across it the damper steadies it.
    const Eigen::Vector3d along = speed > 1e-9 ? Eigen::Vector3d(v_ref / speed) : Eigen::Vector3d::Zero();
    damping_term = -(velocity_D - velocity_D.dot(along) * along);
  }
  reference_D_ = spring_target;
  deviation_m_ = (spring_target - tip_D).norm();
  ++stats_.ticks;
  stats_.deviation_sum_m += deviation_m_;
  stats_.deviation_max_m = std::max(stats_.deviation_max_m, deviation_m_);
  if (fault || gains_.level <= 0) return force_D_;
  force_D_ = gains_.level * (gains_.stiffness_N_per_m * (spring_target - tip_D) + gains_.damping_Ns_per_m * damping_term);
  const double magnitude = force_D_.norm();
  if (!std::isfinite(magnitude)) {
    force_D_.setZero();
    return force_D_;
  }
  if (magnitude > gains_.max_force_N) force_D_ *= gains_.max_force_N / magnitude;
  ++stats_.guided_ticks;
  stats_.force_sum_N += force_D_.norm();
  return force_D_;
}

}  // namespace lapknot::hw
