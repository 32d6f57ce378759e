#include "lapknot/viewer/scope.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace lapknot::viewer {
namespace {

constexpr double kDegree = std::numbers::pi / 180;

MouseState mouse_with(bool left, bool middle, double dx_px, double dy_px, double scroll) {
  return MouseState{dx_px, dy_px, scroll, left, false, middle};
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The instrument-tie scene's trocars and pad (data/scenes/instrument-tie.json).
engine::Snapshot tie_scene() {
  engine::Snapshot s;
  s.instruments[0].present = s.instruments[1].present = true;
  s.instruments[0].pivot = {-0.12, -0.01, 0.078};
  s.instruments[1].pivot = {0.12, -0.01, 0.09};
  s.pad.present = true;
  s.pad.centre = {0, 0, -0.005};
  s.pad.size = {0.06, 0.03, 0.01};
  return s;
}

TEST(Scope, ViewIsThirtyDegreesOffTheShaftAtEveryLensRoll) {
  ScopePose pose;
  for (double pitch : {-0.2, 0.3, 0.9, 1.4}) {
    for (double roll = -3; roll <= 3; roll += 0.5) {
      pose.pitch = pitch;
      pose.yaw = 0.7 * roll;
      pose.lens_roll = roll;
      EXPECT_NEAR(angle_between(scope_view_direction(pose), scope_shaft(pose)), 30 * kDegree, 1e-9)
          << "pitch " << pitch << " roll " << roll;
      EXPECT_NEAR(scope_view_direction(pose).norm(), 1, 1e-12);
    }
  }
  // At lens roll 0 the view turns down from the shaft; half a turn later, up.
  pose = ScopePose{};
  pose.pitch = 0.4;
  EXPECT_LT(scope_view_direction(pose).z(), scope_shaft(pose).z());
  pose.lens_roll = std::numbers::pi;
  EXPECT_GT(scope_view_direction(pose).z(), scope_shaft(pose).z());
}

TEST(Scope, CameraLooksAlongTheViewFromTheLens) {
  ScopePose pose;
  pose.pitch = 0.5;
  pose.yaw = 0.2;
  pose.depth = 0.03;
  const CameraSpec camera = scope_camera(pose);
  EXPECT_LT((camera.eye - (pose.port + 0.03 * scope_shaft(pose))).norm(), 1e-12);
  EXPECT_LT(angle_between(camera.target - camera.eye, scope_view_direction(pose)), 1e-9);
  EXPECT_EQ(camera.fov_y_deg, kScopeFovDeg);
}

TEST(Scope, DefaultPlacementSitsBehindAndBetweenThePortsAndCentresThePad) {
  const engine::Snapshot s = tie_scene();
  const ScopePose pose = default_scope(s);
  EXPECT_NEAR(pose.port.x(), 0, 1e-12);                           // between the instrument ports
  EXPECT_LT(pose.port.y(), s.instruments[0].pivot.y() - 0.04);    // behind them, on the trainee's side
  EXPECT_GT(pose.port.z(), s.instruments[1].pivot.z());
  const CameraSpec camera = scope_camera(pose);
  for (auto [w, h] : {std::pair{1280, 720}, std::pair{800, 600}}) {
    Eigen::Vector2d pixel;
    ASSERT_TRUE(project_to_pixel(camera, w, h, scope_target(s), pixel));
    EXPECT_NEAR(pixel.x(), w / 2.0, 0.5);
    EXPECT_NEAR(pixel.y(), h / 2.0, 0.5);
    // The whole pad top is in the picture.
    for (double sx : {-0.5, 0.5})
      for (double sy : {-0.5, 0.5}) {
        const Eigen::Vector3d corner = s.pad.centre + Eigen::Vector3d(sx * 0.06, sy * 0.03, 0.005);
        ASSERT_TRUE(project_to_pixel(camera, w, h, corner, pixel));
        EXPECT_GT(pixel.x(), 0);
        EXPECT_LT(pixel.x(), w);
        EXPECT_GT(pixel.y(), 0);
        EXPECT_LT(pixel.y(), h);
      }
  }
  // The shaft is not aimed at the pad: the 30-degree lens is what looks at it.
  EXPECT_NEAR(angle_between(scope_target(s) - scope_lens(pose), scope_shaft(pose)), 30 * kDegree, 1e-6);
}

TEST(Scope, PortsOnTheFarSideTurnTheScopeRound) {
  // data/scenes/needle-pass.json: the trocars at +y. The trainee stands there, so the camera port
  // is further +y and the scope looks towards -y, still centred on the pad.
  engine::Snapshot s = tie_scene();
  s.instruments[0].pivot = {-0.1, 0.06, 0.12};
  s.instruments[1].pivot = {0.1, 0.06, 0.12};
  const ScopePose pose = default_scope(s);
  EXPECT_LT((pose.port - Eigen::Vector3d(0, 0.11, 0.14)).norm(), 1e-12);
  EXPECT_LT(scope_view_direction(pose).y(), 0);
  Eigen::Vector2d pixel;
  ASSERT_TRUE(project_to_pixel(scope_camera(pose), 800, 600, scope_target(s), pixel));
  EXPECT_NEAR(pixel.x(), 400, 0.5);
  EXPECT_NEAR(pixel.y(), 300, 0.5);
}

TEST(Scope, WithoutPortsTheDocumentedDefaultPortIsUsed) {
  engine::Snapshot s;
  s.thread = {{0.01, 0.02, 0}, {0.03, 0.02, 0}};
  EXPECT_LT((scope_port(s) - (Eigen::Vector3d(0.02, 0.02, 0) + kDefaultScopePortOffset)).norm(), 1e-12);
  Eigen::Vector2d pixel;
  ASSERT_TRUE(project_to_pixel(scope_camera(default_scope(s)), 640, 480, {0.02, 0.02, 0}, pixel));
  EXPECT_NEAR(pixel.x(), 320, 0.5);
  EXPECT_NEAR(pixel.y(), 240, 0.5);
}

TEST(Scope, DraggingOrbitsAboutTheFixedPortAndTheWheelSlidesAlongTheShaft) {
  const ScopePose start = default_scope(tie_scene());
  ScopeControls controls(start);
  controls.update({}, mouse_with(true, false, 40, -25, 0), 0.016, false);
  const ScopePose& moved = controls.pose();
  EXPECT_EQ(moved.port, start.port);  // the pivot does not move
  EXPECT_GT(moved.yaw, start.yaw);
  EXPECT_LT(moved.pitch, start.pitch);
  // The lens stays on the shaft through the port, at its depth.
  EXPECT_NEAR((scope_lens(moved) - moved.port).norm(), start.depth, 1e-12);
  EXPECT_LT(angle_between(scope_lens(moved) - moved.port, scope_shaft(moved)), 1e-9);

  MouseState wheel = mouse_with(false, false, 0, 0, 2);
  const double before = (scope_lens(controls.pose()) - scope_target(tie_scene())).norm();
  controls.update({}, wheel, 0.016, false);
  EXPECT_NEAR(controls.pose().depth, start.depth + 0.01, 1e-12);
  EXPECT_LT((scope_lens(controls.pose()) - scope_target(tie_scene())).norm(), before);  // inserted: closer
  wheel.scroll = -1000;
  controls.update({}, wheel, 0.016, false);
  EXPECT_EQ(controls.pose().depth, kScopeMinDepth);
  EXPECT_EQ(controls.pose().port, start.port);
}

TEST(Scope, TheMouseDrivingAnInstrumentMovesTheScopeOnlyWithTheMiddleButton) {
  const ScopePose start = default_scope(tie_scene());
  ScopeControls controls(start);
  MouseState mouse = mouse_with(true, false, 50, 0, 3);
  controls.update({}, mouse, 0.016, true);
  EXPECT_EQ(controls.pose().yaw, start.yaw);
  EXPECT_EQ(controls.pose().depth, start.depth);
  mouse.left = false;
  mouse.middle = true;
  controls.update({}, mouse, 0.016, true);
  EXPECT_GT(controls.pose().yaw, start.yaw);
  EXPECT_GT(controls.pose().depth, start.depth);
}

TEST(Scope, RAndFTurnTheAngledViewAboutTheShaft) {
  const ScopePose start = default_scope(tie_scene());
  ScopeControls controls(start);
  KeyStates keys;
  keys.set(Key::R, true);
  controls.update(keys, {}, 0.5, false);
  EXPECT_NEAR(controls.pose().lens_roll, 0.75, 1e-12);
  const Eigen::Vector3d view = scope_view_direction(controls.pose());
  EXPECT_GT(angle_between(view, scope_view_direction(start)), 0.3);
  EXPECT_NEAR(angle_between(view, scope_shaft(start)), 30 * kDegree, 1e-9);  // the shaft did not move
  keys.set(Key::R, false);
  keys.set(Key::F, true);
  controls.update(keys, {}, 0.5, false);
  EXPECT_NEAR(controls.pose().lens_roll, 0, 1e-12);
}

}  // namespace
}  // namespace lapknot::viewer
