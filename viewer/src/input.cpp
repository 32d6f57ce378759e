#include "lapknot/viewer/input.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lapknot::viewer {
namespace {

double axis(const KeyStates& keys, Key positive, Key negative) {
  return (keys[positive] ? 1.0 : 0.0) - (keys[negative] ? 1.0 : 0.0);
}

double wrap_angle(double a) {
  const double two_pi = 2 * std::numbers::pi;
  a = std::fmod(a, two_pi);
  if (a <= -std::numbers::pi) a += two_pi;
  if (a > std::numbers::pi) a -= two_pi;
  return a;
}

struct InstrumentKeys {
  Key pitch_up, pitch_down, yaw_left, yaw_right, pull_out, push_in, roll_minus, roll_plus, close_jaw;
};
constexpr InstrumentKeys kKeys[2] = {
    {Key::W, Key::S, Key::A, Key::D, Key::Q, Key::E, Key::Z, Key::X, Key::C},
    {Key::I, Key::K, Key::J, Key::L, Key::U, Key::O, Key::N, Key::M, Key::B},
};

}  // namespace

InstrumentKeyboardInput::InstrumentKeyboardInput(KeyboardInputSpec spec) : spec_(spec) {
  for (int k = 0; k < 2; ++k) {
    pitch_[k] = spec_.initial_pitch_rad;
    yaw_[k] = spec_.initial_yaw_rad[k];
    samples_[k].direction_D = hw::direction_from_pitch_yaw(pitch_[k], yaw_[k]);
    samples_[k].insertion_depth_m = spec_.initial_insertion_m;
    samples_[k].jaw_opening = 1.0;
  }
}

void InstrumentKeyboardInput::update(const KeyStates& keys, const MouseState& mouse, double dt) {
  if (keys[Key::Tab] && !tab_was_down_) selected_ = 1 - selected_;
  tab_was_down_ = keys[Key::Tab];
  for (int k = 0; k < 2; ++k) {
    const InstrumentKeys& map = kKeys[k];
    double d_pitch = spec_.angle_rate_rad_per_s * dt * axis(keys, map.pitch_up, map.pitch_down);
    double d_yaw = spec_.angle_rate_rad_per_s * dt * axis(keys, map.yaw_right, map.yaw_left);
    double d_insertion = spec_.insertion_rate_m_per_s * dt * axis(keys, map.push_in, map.pull_out);
    bool close = keys[map.close_jaw];
    if (k == selected_) {
      if (mouse.left) {
        d_yaw += spec_.mouse_rad_per_px * mouse.dx_px;
        d_pitch -= spec_.mouse_rad_per_px * mouse.dy_px;  // screen y grows downwards
      }
      d_insertion += spec_.scroll_m_per_step * mouse.scroll;
      close = close || mouse.right;
    }
    pitch_[k] = std::clamp(pitch_[k] + d_pitch, -spec_.max_pitch_yaw_rad, spec_.max_pitch_yaw_rad);
    yaw_[k] = std::clamp(yaw_[k] + d_yaw, -spec_.max_pitch_yaw_rad, spec_.max_pitch_yaw_rad);
    hw::DeviceSample& s = samples_[k];
    s.timestamp_s += dt;
    s.direction_D = hw::direction_from_pitch_yaw(pitch_[k], yaw_[k]);
    s.insertion_depth_m = std::clamp(s.insertion_depth_m + d_insertion, spec_.min_insertion_m, spec_.max_insertion_m);
    s.roll_rad = wrap_angle(s.roll_rad + spec_.roll_rate_rad_per_s * dt * axis(keys, map.roll_plus, map.roll_minus));
    // The jaws move towards closed while the key is held and spring back open when released,
    // like a grasper handle.
    const double target = close ? 0.0 : 1.0, step = spec_.jaw_rate_per_s * dt;
    s.jaw_opening = s.jaw_opening < target ? std::min(target, s.jaw_opening + step) : std::max(target, s.jaw_opening - step);
  }
}

ReplayControls::ReplayControls(std::vector<double> frame_times, ReplayControlsSpec spec)
    : times_(std::move(frame_times)), spec_(spec) {
  time_ = start_time();
}

void ReplayControls::set_speed(double speed) { speed_ = std::clamp(speed, spec_.min_speed, spec_.max_speed); }

void ReplayControls::seek(double t) { time_ = std::clamp(t, start_time(), end_time()); }

std::size_t ReplayControls::frame() const {
  if (times_.empty()) return 0;
  const auto after = std::upper_bound(times_.begin(), times_.end(), time_);
  return after == times_.begin() ? 0 : std::size_t(after - times_.begin()) - 1;
}

void ReplayControls::step_frames(int count) {
  playing_ = false;
  if (times_.empty()) return;
  const long target = std::clamp(long(frame()) + count, 0L, long(times_.size()) - 1);
  time_ = times_[std::size_t(target)];
}

void ReplayControls::update(const KeyStates& keys, double dt) {
  auto pressed = [&](Key key) { return keys[key] && !previous_[key]; };
  if (pressed(Key::Space)) toggle_pause();
  if (pressed(Key::Up)) set_speed(speed_ * 2);
  if (pressed(Key::Down)) set_speed(speed_ / 2);
  if (pressed(Key::Home)) seek(start_time());
  if (pressed(Key::End)) seek(end_time());
  for (int direction : {-1, 1}) {
    if (!pressed(direction < 0 ? Key::Left : Key::Right)) continue;
    if (playing_) seek(time_ + direction * spec_.scrub_step_s);
    else step_frames(direction);
  }
  previous_ = keys;
  if (playing_) seek(time_ + dt * speed_);
}

}  // namespace lapknot::viewer
