#pragma once
// Keyboard and mouse as instruments and as replay controls, without any window system: the
// window translates GLFW keys into KeyStates, and these classes only see those, so they are
// testable and reusable by any front end.
//
// InstrumentKeyboardInput keeps, per instrument, the trocar coordinates a device would report
// (pitch, yaw, insertion, roll, jaw) and integrates them from held keys at fixed rates:
//   left  instrument: W/S pitch, A/D yaw, Q/E insertion out/in, Z/X roll, hold C to close the jaws
//   right instrument: I/K pitch, J/L yaw, U/O insertion out/in, N/M roll, hold B to close the jaws
//   mouse: Tab picks the instrument; dragging with the left button tilts it, the wheel inserts,
//          holding the right button closes its jaws.
// ReplayControls: Space pause/play, Left/Right scrub (one frame when paused, scrub_step_s when
// playing), Up/Down double/halve the speed, Home/End jump to the start/end.
#include <array>
#include <cstddef>
#include <vector>

#include "lapknot/hw/device.hpp"

namespace lapknot::viewer {

enum class Key : int {
  W, A, S, D, Q, E, Z, X, C,
  I, J, K, L, U, O, N, M, B,
  R, F,  // the scope's angled view (ScopeControls)
  Space, Left, Right, Up, Down, Home, End, Tab, Escape,
  Enter,  // with Escape: ends a live session (end_key_pressed)
  Count
};

struct KeyStates {
  std::array<bool, std::size_t(Key::Count)> down{};
  bool operator[](Key key) const { return down[std::size_t(key)]; }
  void set(Key key, bool pressed) { down[std::size_t(key)] = pressed; }
};

// The keys that end a live session as Ctrl-C does (and leave the score at its end): Escape or Enter.
inline bool end_key_pressed(const KeyStates& keys) { return keys[Key::Escape] || keys[Key::Enter]; }
inline constexpr const char* kEndKeyHint = "Esc or Enter: end the attempt";

struct MouseState {
  double dx_px = 0, dy_px = 0;  // motion since the previous update
  double scroll = 0;            // wheel steps since the previous update (positive: away from the user)
  bool left = false, right = false, middle = false;
};

struct KeyboardInputSpec {
  double angle_rate_rad_per_s = 0.6;      // pitch and yaw while a key is held
  double insertion_rate_m_per_s = 0.05;
  double roll_rate_rad_per_s = 2.0;
  double jaw_rate_per_s = 4.0;            // jaw opening units (0..1) per second
  double mouse_rad_per_px = 0.003;
  double scroll_m_per_step = 0.004;
  // Each of pitch and yaw stays within +-max_pitch_yaw_rad: the combined angle from the trocar
  // axis, acos(cos p cos y), is then at most 1.06 rad, inside a Xitact-class cone (1.2 rad).
  double max_pitch_yaw_rad = 0.8;
  double min_insertion_m = -0.04, max_insertion_m = 0.32;
  std::array<double, 2> initial_yaw_rad{-0.3, 0.3};  // instruments start converging on the pad
  double initial_pitch_rad = 0.2;
  double initial_insertion_m = 0.12;
};

class InstrumentKeyboardInput {
 public:
  explicit InstrumentKeyboardInput(KeyboardInputSpec spec = {});
  void update(const KeyStates& keys, const MouseState& mouse, double dt);
  // Trocar coordinates of instrument 0 (left) or 1 (right), as an hw::DeviceSample.
  const hw::DeviceSample& sample(int instrument) const { return samples_[instrument]; }
  double pitch(int instrument) const { return pitch_[instrument]; }
  double yaw(int instrument) const { return yaw_[instrument]; }
  int selected() const { return selected_; }

 private:
  KeyboardInputSpec spec_;
  std::array<hw::DeviceSample, 2> samples_;
  std::array<double, 2> pitch_{}, yaw_{};
  int selected_ = 1;
  bool tab_was_down_ = false;
};

struct ReplayControlsSpec {
  double min_speed = 1.0 / 16, max_speed = 16;
  double scrub_step_s = 1.0;
};

class ReplayControls {
 public:
  // frame_times: the simulated time of each frame, non-decreasing.
  explicit ReplayControls(std::vector<double> frame_times, ReplayControlsSpec spec = {});
  // Reacts to key presses (edges, not held keys) and advances the clock by dt * speed when playing.
  void update(const KeyStates& keys, double dt);

  void toggle_pause() { playing_ = !playing_; }
  void set_speed(double speed);
  void seek(double t);
  void step_frames(int count);  // pauses, then moves `count` frames (negative: back)

  bool playing() const { return playing_; }
  double speed() const { return speed_; }
  double time() const { return time_; }
  std::size_t frame() const;  // the last frame whose time is <= time()
  bool at_end() const { return time_ >= end_time(); }

 private:
  double start_time() const { return times_.empty() ? 0 : times_.front(); }
  double end_time() const { return times_.empty() ? 0 : times_.back(); }
  std::vector<double> times_;
  ReplayControlsSpec spec_;
  KeyStates previous_;
  bool playing_ = true;
  double speed_ = 1, time_ = 0;
};

}  // namespace lapknot::viewer
