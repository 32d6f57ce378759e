#include "lapknot/viewer/input.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace lapknot::viewer {
namespace {

KeyStates holding(std::initializer_list<Key> keys) {
  KeyStates states;
  for (Key k : keys) states.set(k, true);
  return states;
}

TEST(InstrumentKeyboardInput, HeldKeysIntegrateAtTheirRates) {
  KeyboardInputSpec spec;
  InstrumentKeyboardInput input(spec);
  const double pitch0 = input.pitch(0), yaw1 = input.yaw(1);
  const double depth0 = input.sample(0).insertion_depth_m;
  for (int k = 0; k < 10; ++k) input.update(holding({Key::W, Key::E, Key::L}), {}, 0.05);
  EXPECT_NEAR(input.pitch(0), pitch0 + spec.angle_rate_rad_per_s * 0.5, 1e-12);
  EXPECT_NEAR(input.sample(0).insertion_depth_m, depth0 + spec.insertion_rate_m_per_s * 0.5, 1e-12);
  EXPECT_NEAR(input.yaw(1), yaw1 + spec.angle_rate_rad_per_s * 0.5, 1e-12);
  EXPECT_NEAR(input.sample(0).timestamp_s, 0.5, 1e-12);
  // The sample's direction is the device convention's function of pitch and yaw.
  EXPECT_NEAR((input.sample(0).direction_D - hw::direction_from_pitch_yaw(input.pitch(0), input.yaw(0))).norm(), 0,
              1e-15);
}

TEST(InstrumentKeyboardInput, StaysInsideTheDeviceEnvelope) {
  KeyboardInputSpec spec;
  InstrumentKeyboardInput input(spec);
  for (int k = 0; k < 400; ++k) input.update(holding({Key::W, Key::D, Key::E, Key::X}), {}, 0.05);
  EXPECT_DOUBLE_EQ(input.pitch(0), spec.max_pitch_yaw_rad);
  EXPECT_DOUBLE_EQ(input.yaw(0), spec.max_pitch_yaw_rad);
  EXPECT_DOUBLE_EQ(input.sample(0).insertion_depth_m, spec.max_insertion_m);
  const double off_axis = std::acos(-input.sample(0).direction_D.z());
  EXPECT_LT(off_axis, hw::DeviceLimits{}.max_angle_from_axis_rad);
  EXPECT_GT(input.sample(0).roll_rad, -M_PI);
  EXPECT_LE(input.sample(0).roll_rad, M_PI);
}

TEST(InstrumentKeyboardInput, JawsCloseWhileHeldAndSpringOpen) {
  KeyboardInputSpec spec;
  InstrumentKeyboardInput input(spec);
  EXPECT_DOUBLE_EQ(input.sample(1).jaw_opening, 1.0);
  input.update(holding({Key::B}), {}, 0.1);
  EXPECT_NEAR(input.sample(1).jaw_opening, 1.0 - spec.jaw_rate_per_s * 0.1, 1e-12);
  input.update(holding({Key::B}), {}, 1.0);
  EXPECT_DOUBLE_EQ(input.sample(1).jaw_opening, 0.0);
  EXPECT_DOUBLE_EQ(input.sample(0).jaw_opening, 1.0);  // the other instrument is untouched
  input.update({}, {}, 1.0);
  EXPECT_DOUBLE_EQ(input.sample(1).jaw_opening, 1.0);
}

TEST(InstrumentKeyboardInput, MouseDrivesTheSelectedInstrumentAndTabSwitches) {
  KeyboardInputSpec spec;
  InstrumentKeyboardInput input(spec);
  ASSERT_EQ(input.selected(), 1);
  MouseState drag;
  drag.left = true;
  drag.dx_px = 100;
  const double yaw0 = input.yaw(0), yaw1 = input.yaw(1);
  input.update({}, drag, 0.01);
  EXPECT_NEAR(input.yaw(1), yaw1 + 100 * spec.mouse_rad_per_px, 1e-12);
  EXPECT_DOUBLE_EQ(input.yaw(0), yaw0);
  input.update(holding({Key::Tab}), {}, 0.01);
  input.update(holding({Key::Tab}), {}, 0.01);  // still held: no second switch
  EXPECT_EQ(input.selected(), 0);
  MouseState wheel;
  wheel.scroll = 2;
  const double depth = input.sample(0).insertion_depth_m;
  input.update({}, wheel, 0.01);
  EXPECT_NEAR(input.sample(0).insertion_depth_m, depth + 2 * spec.scroll_m_per_step, 1e-12);
}

TEST(ReplayControls, PlaysAtSpeedAndPicksTheFrameAtOrBeforeTheClock) {
  ReplayControls controls({0.0, 0.1, 0.2, 0.3, 0.4});
  EXPECT_TRUE(controls.playing());
  controls.update({}, 0.15);
  EXPECT_EQ(controls.frame(), 1u);
  controls.update(holding({Key::Up}), 0.0);  // x2
  EXPECT_DOUBLE_EQ(controls.speed(), 2.0);
  controls.update({}, 0.05);  // +0.1 s of replay
  EXPECT_NEAR(controls.time(), 0.25, 1e-12);
  EXPECT_EQ(controls.frame(), 2u);
  controls.update({}, 10.0);
  EXPECT_TRUE(controls.at_end());
  EXPECT_EQ(controls.frame(), 4u);
}

TEST(ReplayControls, PauseScrubAndJump) {
  ReplayControls controls({0.0, 0.1, 0.2, 0.3, 0.4}, {.min_speed = 0.25, .max_speed = 4, .scrub_step_s = 0.2});
  controls.update(holding({Key::Space}), 0.0);
  EXPECT_FALSE(controls.playing());
  controls.update({}, 1.0);  // paused: the clock stands still
  EXPECT_DOUBLE_EQ(controls.time(), 0.0);
  controls.update(holding({Key::Right}), 0.0);
  controls.update(holding({Key::Right}), 0.0);  // held, not pressed again
  EXPECT_EQ(controls.frame(), 1u);
  controls.update({}, 0.0);
  controls.update(holding({Key::Right}), 0.0);
  EXPECT_EQ(controls.frame(), 2u);
  controls.update(holding({Key::End}), 0.0);
  EXPECT_EQ(controls.frame(), 4u);
  controls.update(holding({Key::Home}), 0.0);
  EXPECT_EQ(controls.frame(), 0u);
  controls.update(holding({Key::Space}), 0.0);  // play again, then scrub by scrub_step_s
  controls.update(holding({Key::Right}), 0.0);
  EXPECT_NEAR(controls.time(), 0.2, 1e-12);
  for (int k = 0; k < 5; ++k) {
    controls.update(holding({Key::Down}), 0.0);
    controls.update({}, 0.0);
  }
  EXPECT_DOUBLE_EQ(controls.speed(), 0.25);  // clamped
}

}  // namespace
}  // namespace lapknot::viewer
