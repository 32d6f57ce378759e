#pragma once
// Shared by the GL tests: a context (or the reason there is none, for GTEST_SKIP), pixel
// classifiers and the straight-thread scene whose projection the tests know.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>

#include "display.hpp"
#include "lapknot/viewer/offscreen.hpp"
#include "lapknot/viewer/scene_mesh.hpp"

namespace lapknot::viewer::testing {

inline std::unique_ptr<OffscreenContext> offscreen_context(std::string& why) {
  const std::string display = ensure_display();  // only needed by the GLFW fallback
  try {
    return std::make_unique<OffscreenContext>();
  } catch (const DisplayUnavailable& e) {
    why = std::string(e.what()) + (display.empty() ? "" : "; " + display);
    return nullptr;
  }
}

// The thread's blue (ScenePalette::thread, lit): blue clearly dominant. Lighting scales the
// colour by 0.22..1.1 plus a grey highlight, which keeps blue ahead of red by far more than 30.
inline bool is_thread_colour(const std::uint8_t* rgba) {
  return rgba[2] > 60 && rgba[2] > rgba[0] + 30 && rgba[2] > rgba[1] + 20;
}

inline bool is_background(const std::uint8_t* rgba, const RenderOptions& options = {}) {
  for (int c = 0; c < 3; ++c)
    if (std::abs(int(rgba[c]) - int(options.background[c] * 255 + 0.5f)) > 1) return false;
  return true;
}

// 6 cm of 1 mm thread along x through the origin, seen from straight above.
inline engine::Snapshot straight_thread() {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k <= 60; ++k) points.emplace_back(-0.03 + 0.001 * k, 0, 0);
  return snapshot_from_points(points, 1e-3);
}

inline CameraSpec straight_thread_camera() {
  return framing_camera({{-0.04, -0.02, 0}, {0.04, 0.02, 0}}, CameraView::Top);
}

// Checks an image of testing::straight_thread() from testing::straight_thread_camera(): thread
// blue along the projected axis, background everywhere farther than the tube's projected radius
// (plus 2 px of anti-aliasing-free rasterisation slack).
inline void expect_straight_thread_drawn(const Image& image) {
  const CameraSpec camera = straight_thread_camera();
  const engine::Snapshot snapshot = straight_thread();
  Eigen::Vector2d left, right, edge;
  ASSERT_TRUE(project_to_pixel(camera, image.width, image.height, snapshot.thread.front(), left));
  ASSERT_TRUE(project_to_pixel(camera, image.width, image.height, snapshot.thread.back(), right));
  const double radius = snapshot.thread_diameter / 2 * kThreadVisibilityScale;
  ASSERT_TRUE(project_to_pixel(camera, image.width, image.height, Eigen::Vector3d(0, radius, 0), edge));
  const double half_width_px = std::abs(edge.y() - image.height / 2.0);
  ASSERT_GT(half_width_px, 1.5) << "the test scene must draw the thread several pixels wide";

  int thread_pixels_on_axis = 0, samples = 0;
  for (double s = 0.05; s <= 0.95; s += 0.01, ++samples) {
    const Eigen::Vector2d p = left + s * (right - left);
    if (is_thread_colour(image.pixel(int(p.x()), int(p.y())))) ++thread_pixels_on_axis;
  }
  EXPECT_EQ(thread_pixels_on_axis, samples);

  int stray = 0, thread_total = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const bool near_axis = std::abs(y + 0.5 - left.y()) <= half_width_px + 2 && x + 0.5 >= left.x() - half_width_px - 2 &&
                             x + 0.5 <= right.x() + half_width_px + 2;
      if (is_thread_colour(image.pixel(x, y))) ++thread_total;
      if (!near_axis && !is_background(image.pixel(x, y))) ++stray;
    }
  }
  EXPECT_EQ(stray, 0) << "pixels drawn away from the thread";
  // The band is about (right - left) x 2 half-widths; most of it is thread.
  EXPECT_GT(thread_total, 0.6 * (right.x() - left.x()) * 2 * half_width_px);
}

}  // namespace lapknot::viewer::testing
