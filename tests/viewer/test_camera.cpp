#include "lapknot/viewer/camera.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace lapknot::viewer
