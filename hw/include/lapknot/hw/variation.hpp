#pragma once
// A person's hand on top of an exact script (issue 19.7). The bundled expert trajectories are
// exact; a person is never exact (docs/domain.md section 7): their tempo differs from one attempt to
// the next by 10-20%, they start a little late, pause to look, hit targets within a millimetre or
// two and their tip trembles by a few tenths of a millimetre at 8-12 Hz. A HandVariation says how
// one hand departs from its script in one attempt; VariedDevice plays a device through it.
//
// A person's tempo, start and pauses belong to the whole person, so both hands share them; where
// each tip lands and the phase of its tremor are the hand's own. draw_variation() draws the shared
// fields from the seed alone and the hand's fields from the seed and the hand, so the two hands of
// one seed are one person.
//
// The draws use their own generator (splitmix64) and their own mapping to [0, 1): the standard
// library's distributions differ between implementations, and a seed must name the same hand on
// every build.
#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include <lapknot/hw/device.hpp>

namespace lapknot::hw {

struct HandVariation {
  // Shared by both hands of one person.
  double tempo = 1.0;       // script seconds per second: > 1 is faster than the script
  double delay_s = 0.0;     // the hand starts this late (holds the script's first pose until then)
  double pause_at_s = -1;   // script time at which the hand holds still (< 0: no pause) ...
  double pause_s = 0.0;     // ... for this many seconds
  double tremor_hz = 10.0;  // frequency of the tremor
  // The hand's own.
  Eigen::Vector3d tip_offset_m = Eigen::Vector3d::Zero();  // constant offset of the tip, frame D
  // Tremor: each axis of D a sine of amplitude tremor_m / sqrt(3) with its own phase, so that the
  // tip never moves more than tremor_m from where the script (plus offset) puts it.
  double tremor_m = 0.0;
  std::array<double, 3> tremor_phase{0.0, 0.0, 0.0};  // rad, per axis of D

  // Script time at session time t (see VariedDevice::read for the formula).
  double script_time(double t_s) const;
  // The tremor's displacement of the tip at session time t, frame D.
  Eigen::Vector3d tremor_D(double t_s) const;
  // "tempo 1.07, delay 0.04 s, pause 2.0 s at 3.1 s, offset 0.62 mm, tremor 0.30 mm at 9.4 Hz"
  std::string describe() const;
};

// Where draw_variation draws from. The defaults are docs/domain.md section 7's expert hand.
struct VariationRanges {
  double tempo_min = 0.85, tempo_max = 1.15;
  double delay_max_s = 0.1;            // delay uniform in [0, delay_max_s]
  double tip_offset_max_m = 1e-3;      // offset magnitude uniform in [0, max], direction uniform
  double tremor_m = 0.3e-3;            // every hand trembles this much ...
  double tremor_hz_min = 8.0, tremor_hz_max = 12.0;  // ... at a frequency uniform in this range
  double pause_probability = 0.5;      // the fraction of seeds (people) that pause once
  double pause_s = 2.0;
  // The script's length: a pause falls at a time uniform in its middle half. 0: no pause is drawn.
  double script_duration_s = 0.0;
};

// The variation of hand `hand_index` (0 left, 1 right) of the person `seed`. Deterministic: the
// same arguments give the same variation on every build. Tempo, delay, pause and tremor frequency
// depend on seed (and the ranges) only; the offset and the tremor phases also on hand_index.
HandVariation draw_variation(std::uint64_t seed, const VariationRanges& ranges, int hand_index = 0);

// A device played through a HandVariation. Owns the device it varies (opened and closed with it).
// Roll, jaw and buttons pass through; only time and the tip's position are varied.
class VariedDevice final : public InstrumentDevice {
 public:
  VariedDevice(std::unique_ptr<InstrumentDevice> inner, const HandVariation& variation);
  void open() override { inner_->open(); }
  // Allocation-free: reads the inner device at the script time, then moves the tip.
  ReadStatus read(double t_now_s, DeviceSample& sample) override;
  void write(const ForceCommand& command) override { inner_->write(command); }
  std::string_view kind() const override { return kind_; }  // "varied " + the inner's: "varied scripted"
  const DeviceLimits& limits() const override { return inner_->limits(); }
  void close() override { inner_->close(); }

  const HandVariation& variation() const { return variation_; }
  InstrumentDevice& inner() { return *inner_; }

 private:
  std::unique_ptr<InstrumentDevice> inner_;
  HandVariation variation_;
  std::string kind_;
};

}  // namespace lapknot::hw
