#include "lapknot/viewer/camera.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace lapknot::viewer {
namespace {

TEST(Camera, TargetProjectsToTheImageCentre) {
  const CameraSpec camera = laparoscope_camera(Eigen::Vector3d(0.01, 0.02, -0.03));
  Eigen::Vector2d pixel;
  ASSERT_TRUE(project_to_pixel(camera, 640, 480, camera.target, pixel));
  EXPECT_NEAR(pixel.x(), 320, 1e-3);
  EXPECT_NEAR(pixel.y(), 240, 1e-3);
}

TEST(Camera, TopViewMapsWorldAxesToScreenAxes) {
  // Looking down -z with +y up on screen: +x goes right, +y goes up (smaller row).
  const CameraSpec camera = framing_camera({{-0.05, -0.05, 0}, {0.05, 0.05, 0}}, CameraView::Top);
  Eigen::Vector2d centre, right, up;
  ASSERT_TRUE(project_to_pixel(camera, 800, 600, {0, 0, 0}, centre));
  ASSERT_TRUE(project_to_pixel(camera, 800, 600, {0.01, 0, 0}, right));
  ASSERT_TRUE(project_to_pixel(camera, 800, 600, {0, 0.01, 0}, up));
  EXPECT_GT(right.x(), centre.x() + 1);
  EXPECT_NEAR(right.y(), centre.y(), 1e-6);
  EXPECT_LT(up.y(), centre.y() - 1);
  EXPECT_NEAR(up.x(), centre.x(), 1e-6);
}

TEST(Camera, FieldOfViewMatchesTheProjection) {
  // A point at the top edge of a 70 degree view: tan(35 deg) * distance above the axis.
  CameraSpec camera;
  camera.eye = {0, 0, 1};
  camera.target = {0, 0, 0};
  camera.up = {0, 1, 0};
  camera.fov_y_deg = 70;
  Eigen::Vector2d pixel;
  ASSERT_TRUE(project_to_pixel(camera, 1000, 500, {0, std::tan(35 * M_PI / 180), 0}, pixel));
  EXPECT_NEAR(pixel.y(), 0.0, 1e-3);
  EXPECT_FALSE(project_to_pixel(camera, 1000, 500, {0, 0, 2}, pixel));  // behind the eye
}

TEST(Camera, FramingKeepsEveryPointInView) {
  const std::vector<Eigen::Vector3d> points = {{0.1, 0.2, 0.0}, {0.14, 0.21, 0.01}, {0.12, 0.25, -0.02}};
  for (CameraView view : {CameraView::Top, CameraView::Side, CameraView::Laparoscope}) {
    const CameraSpec camera = framing_camera(points, view);
    for (const auto& p : points) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(project_to_pixel(camera, 1280, 720, p, pixel));
      EXPECT_GE(pixel.x(), 0);
      EXPECT_LE(pixel.x(), 1280);
      EXPECT_GE(pixel.y(), 0);
      EXPECT_LE(pixel.y(), 720);
    }
  }
}

TEST(Camera, SelfContactPointsFindTheKnotAndNotTheTails) {
  // A straight 10 cm tail, then a closed loop of radius 5 mm that passes back over its own start.
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k <= 100; ++k) points.emplace_back(-0.1 + 0.001 * k, 0, 0);
  for (int k = 1; k <= 60; ++k) {
    const double a = 2 * M_PI * k / 60;
    points.emplace_back(0.005 * std::sin(a), 0.005 * (1 - std::cos(a)), 0.0005);
  }
  const auto core = self_contact_points(points, 0.001, 10);
  ASSERT_FALSE(core.empty());
  // Only points near the origin, where the loop comes back over the tail's end, are in contact:
  // the loop leaves the tail's line as y = x^2 / (2 R), within the 1 mm reach for |x| up to
  // sqrt(2 R reach) = 3.2 mm (plus a little for the node spacing), never 9 cm away at the free end.
  for (const auto& p : core) EXPECT_LT(p.norm(), 0.0045);
  EXPECT_GT(core.size(), 4u);
  EXPECT_TRUE(self_contact_points({{0, 0, 0}, {0.01, 0, 0}, {0.02, 0, 0}}, 0.001, 1).empty());
}

TEST(Camera, KnotFocusKeepsTheCrossingsNearTheAnchorAndWidensThem) {
  // A 0.3 mm thread along x that doubles back twice: it touches itself at x = 0 (on the pad, at
  // z = 0) and again 30 mm up at x = 0.05, where two strands cross in the air.
  std::vector<Eigen::Vector3d> points;
  const double d = 3e-4, link = 5e-4;
  for (int k = -40; k <= 40; ++k) points.emplace_back(k * link, 0, 0);
  for (int k = 40; k >= -40; --k) points.emplace_back(k * link, 2 * d, 0);  // alongside: touching
  for (int k = 0; k <= 120; ++k) points.emplace_back(-0.02 + k * link, 0.01, 0.03);
  for (int k = 0; k <= 40; ++k) points.emplace_back(0.05, 0.02 - k * link, 0.03 + 0.5 * d);  // crosses it
  const Eigen::Vector3d anchor(0, 0, 0);
  bool found = false;
  const auto focus = knot_focus(points, d, 12 * d, &anchor, &found);
  EXPECT_TRUE(found);
  ASSERT_GE(focus.size(), 4u);
  Eigen::Vector3d low = focus.front(), high = focus.front();
  for (const auto& p : focus) low = low.cwiseMin(p), high = high.cwiseMax(p);
  EXPECT_LT(high.z(), 0.005) << "the crossing in the air is left out";
  EXPECT_GE((high - low).norm() / 2, 12 * d - 1e-9) << "widened to at least 12 diameters";
  // Without touching anywhere: the whole thread.
  const std::vector<Eigen::Vector3d> straight{{0, 0, 0}, {0.01, 0, 0}, {0.02, 0, 0}};
  EXPECT_EQ(knot_focus(straight, d, 12 * d, nullptr, &found).size(), 3u);
  EXPECT_FALSE(found);
}

}  // namespace
}  // namespace lapknot::viewer
