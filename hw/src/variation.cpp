#include "lapknot/hw/variation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "lapknot/common/splitmix.hpp"

namespace lapknot::hw {

namespace {

// A seed scrambled into a generator's starting state. Consecutive seeds used as states directly
// give correlated streams (seeds 1, 2, 5 and 9 drew nearly the same second number, the delay),
// so every stream starts from a hash of its seed.
std::uint64_t scrambled(std::uint64_t seed) { return scrambled_seed(seed); }

// The person's stream, and each hand's: the person's seed and the hand mixed so that neighbouring
// seeds and hands give unrelated streams, none equal to the person's.
std::uint64_t person_state(std::uint64_t seed) { return scrambled(seed); }
std::uint64_t hand_state(std::uint64_t seed, int hand_index) {
  return scrambled(scrambled(seed) ^ (0xD1B54A32D192ED03ull * static_cast<std::uint64_t>(hand_index + 1)));
}

}  // namespace

double HandVariation::script_time(double t_s) const {
  // tau: how long the hand has been moving. The pause starts when the script reaches pause_at_s,
  // at tau_p = pause_at_s / tempo, and takes pause_s of it; the script runs at tempo otherwise:
  //   script(t) = tempo * (tau - clamp(tau - tau_p, 0, pause_s)),   tau = max(0, t - delay_s).
  // Without a pause and with tempo 1 and no delay this is t exactly (no rounding), which is what
  // lets a zero variation reproduce its device bit for bit.
  const double tau = std::max(0.0, t_s - delay_s);
  if (pause_at_s < 0 || pause_s <= 0) return tempo * tau;
  const double tau_pause = pause_at_s / tempo;
  return tempo * (tau - std::clamp(tau - tau_pause, 0.0, pause_s));
}

Eigen::Vector3d HandVariation::tremor_D(double t_s) const {
  if (tremor_m == 0) return Eigen::Vector3d::Zero();
  // Each axis at most tremor_m / sqrt(3): the displacement's norm is at most tremor_m.
  const double amplitude = tremor_m / std::sqrt(3.0);
  const double angle = 2 * M_PI * tremor_hz * t_s;
  return amplitude * Eigen::Vector3d(std::sin(angle + tremor_phase[0]), std::sin(angle + tremor_phase[1]),
                                     std::sin(angle + tremor_phase[2]));
}

std::string HandVariation::describe() const {
  char text[160];
  int n = std::snprintf(text, sizeof text, "tempo %.2f, delay %.2f s", tempo, delay_s);
  if (pause_at_s >= 0 && pause_s > 0) {
    n += std::snprintf(text + n, sizeof text - static_cast<std::size_t>(n), ", pause %.1f s at %.1f s", pause_s,
                       pause_at_s);
  }
  std::snprintf(text + n, sizeof text - static_cast<std::size_t>(n), ", offset %.2f mm, tremor %.2f mm at %.1f Hz",
                tip_offset_m.norm() * 1e3, tremor_m * 1e3, tremor_hz);
  return text;
}

HandVariation draw_variation(std::uint64_t seed, const VariationRanges& r, int hand_index) {
  HandVariation v;
  // The person: every draw from the seed's stream, in a fixed order, whether or not it is used
  // (a pause not taken still consumes its time), so no field shifts another's stream.
  SplitMix64 person(person_state(seed));
  v.tempo = person.uniform(r.tempo_min, r.tempo_max);
  v.delay_s = person.uniform(0.0, r.delay_max_s);
  v.tremor_hz = person.uniform(r.tremor_hz_min, r.tremor_hz_max);
  const bool pauses = person.uniform() < r.pause_probability;
  const double pause_at = person.uniform(0.25, 0.75) * r.script_duration_s;
  if (pauses && r.script_duration_s > 0 && r.pause_s > 0) {
    v.pause_at_s = pause_at;
    v.pause_s = r.pause_s;
  }
  v.tremor_m = r.tremor_m;
  // The hand: the offset's direction uniform on the sphere (z uniform in [-1, 1], azimuth uniform).
  SplitMix64 hand(hand_state(seed, hand_index));
  const double z = hand.uniform(-1.0, 1.0);
  const double azimuth = hand.uniform(0.0, 2 * M_PI);
  const double magnitude = hand.uniform(0.0, r.tip_offset_max_m);
  const double ring = std::sqrt(std::max(0.0, 1 - z * z));
  v.tip_offset_m = magnitude * Eigen::Vector3d(ring * std::cos(azimuth), ring * std::sin(azimuth), z);
  for (double& phase : v.tremor_phase) phase = hand.uniform(0.0, 2 * M_PI);
  return v;
}

VariedDevice::VariedDevice(std::unique_ptr<InstrumentDevice> inner, const HandVariation& variation)
    : inner_(std::move(inner)), variation_(variation), kind_("varied " + std::string(inner_->kind())) {}

ReadStatus VariedDevice::read(double t_now_s, DeviceSample& sample) {
  // The inner device read at the script time; its status (end_of_stream once the script time is
  // past its end) is this device's.
  const ReadStatus status = inner_->read(variation_.script_time(t_now_s), sample);
  sample.timestamp_s = t_now_s;
  const Eigen::Vector3d shift_D = variation_.tip_offset_m + variation_.tremor_D(t_now_s);
  if (shift_D.isZero(0.0)) return status;  // nothing moved: the inner's sample, bit for bit
  // tip_D = depth * direction (device.hpp): the moved tip gives both back. The depth keeps the
  // sign it had (a tool pulled back behind the pivot stays behind it), so the direction never
  // flips; a tip at the pivot keeps its direction.
  const Eigen::Vector3d tip_D = tip_position_D(sample) + shift_D;
  const double length = tip_D.norm();
  if (length == 0) {
    sample.insertion_depth_m = 0;
    return status;
  }
  const double sign = tip_D.dot(sample.direction_D) < 0 ? -1.0 : 1.0;
  sample.insertion_depth_m = sign * length;
  sample.direction_D = sign * tip_D / length;
  return status;
}

}  // namespace lapknot::hw
