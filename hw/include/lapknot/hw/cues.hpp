#pragma once
// Event cues (haptic cues for learning, issue 31): short forces at moments a trainee should notice,
// felt beside the guidance spring (guidance.hpp) and sent the same way: the real-time loop adds
// them to the coupling force before ForceOutput, so the sum is clamped to the device's limits,
// rate-limited and ramped down on a fault like any force, and they never reach the physics.
//
//   grasp detent     when the jaws close on the thread: one half-sine pulse along the shaft,
//                    towards the hand (out of the trocar), detent_N at its peak, detent_s long.
//   tension warning  while the most loaded link carries warn_fraction of the suture's breaking
//                    load or more: a sinusoid along the shaft, vibration_N at vibration_Hz. It
//                    stops when the load falls below release_fraction (a hysteresis, so a load
//                    hovering at the line does not chatter), fading out linearly over fade_s.
//   square throw     when the knot tracker sees a throw laid down whose sense is opposite to the
//                    throw before it (the second half of a square knot; the caller says so:
//                    square_throw_laid): a double tap along the shaft towards the hand, two half
//                    sines of square_N, each a third of square_s long, a third apart. Its rhythm
//                    tells it from the grasp's single detent.
//
// Defaults: a 0.5 N, 40 ms detent; a 0.3 N, 100 Hz vibration from 80% of the breaking load, off
// below 75%, faded over 20 ms; a 0.5 N double tap over 60 ms (20 ms taps, 20 ms apart). All are
// far under the device's clamp (30 N on the Xitact, 5 N of guidance at most) and under the 1 N a
// hand notices as a pull: taps and a buzz, not a push. At the loop's 1 kHz a 100 Hz sinusoid has
// 10 samples a period. Safe ranges (validate_cue_gains): amplitudes 0-1 N, detent 5-200 ms,
// 10-250 Hz (at most a quarter of the tick rate), fractions 0.1-1 with release below warn, fade
// 1-200 ms, square throw 15-300 ms. Scaled by the guidance stage's level (0: none).
#include <lapknot/hw/device.hpp>

#include <cstdint>
#include <string>

namespace lapknot::hw {

inline constexpr double kCueMaxAmplitudeN = 1.0;

struct CueGains {
  bool enabled = true;
  double detent_N = 0.5;
  double detent_s = 0.04;
  double vibration_N = 0.3;
  double vibration_Hz = 100.0;
  double warn_fraction = 0.8;     // of the suture's breaking load
  double release_fraction = 0.75;
  double fade_s = 0.02;
  double square_N = 0.5;
  double square_s = 0.06;         // both taps and the gap between them
};

// Throws InputError(source, field_prefix + "detent_N", ...) etc. naming the allowed range.
void validate_cue_gains(const CueGains& gains, double dt, const std::string& source, const std::string& field_prefix = "");

struct CueStats {
  std::uint64_t detents = 0;         // grasps that started a detent
  std::uint64_t warnings = 0;        // times the tension warning started
  std::uint64_t warning_ticks = 0;   // ticks the vibration was on (fading included)
  std::uint64_t squares = 0;         // square throws that started a double tap
};

// One instrument's cues. Allocation-free, deterministic (the vibration's phase is counted in
// ticks from the warning's start), and zero at once on a fault: a fault also cancels the detent
// and the warning, which start again only from a new grasp or a new crossing.
class EventCues {
 public:
  EventCues() = default;  // disabled: zero force
  EventCues(const CueGains& gains, double dt);

  // This tick's cue in D. grasped: the jaws closed on the thread this tick; tension_ratio: the most
  // loaded link's tension over the breaking load (0 without one); shaft_D: the instrument's shaft
  // direction (unit, into the body); level: the guidance stage's share (0..1).
  const Eigen::Vector3d& update(bool grasped, double tension_ratio, const Eigen::Vector3d& shaft_D, double level,
                                bool fault);

  // A throw was laid square (a knot tracker's verdict, after this tick): the double tap starts at
  // the next update (felt from its own tick), restarting one under way; a fault there cancels it.
  void square_throw_laid() { square_pending_ = gains_.enabled; }

  const Eigen::Vector3d& force_D() const { return force_D_; }
  bool warning() const { return warning_; }
  const CueStats& stats() const { return stats_; }

 private:
  CueGains gains_{false};
  double dt_ = 1e-3;
  std::int64_t detent_tick_ = -1;   // ticks into the detent, -1: none
  std::int64_t detent_ticks_ = 0;
  bool warning_ = false;            // the load is over the line (with hysteresis)
  std::int64_t vibration_tick_ = -1;  // ticks since the vibration started, -1: none
  std::int64_t fade_left_ = 0;      // ticks of fade left after the warning ended
  std::int64_t fade_ticks_ = 0;
  bool square_pending_ = false;
  std::int64_t square_tick_ = -1;   // ticks into the double tap, -1: none
  std::int64_t tap_ticks_ = 1;      // ticks of one tap (and of the gap)
  Eigen::Vector3d force_D_ = Eigen::Vector3d::Zero();
  CueStats stats_;
};

}  // namespace lapknot::hw
