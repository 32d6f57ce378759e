#include "lapknot/viewer/renderer.hpp"

#include <gtest/gtest.h>

#include "gl_support.hpp"

namespace lapknot::viewer {
namespace {

TEST(Renderer, StraightThreadAppearsWhereItProjects) {
  std::string why;
  auto context = testing::offscreen_context(why);
  if (!context) GTEST_SKIP() << "no OpenGL context: " << why;
  RenderOptions options;
  options.hud = false;
  const Image image = context->render(testing::straight_thread(), testing::straight_thread_camera(), 640, 480, options);
  testing::expect_straight_thread_drawn(image);
}

TEST(Renderer, EmptySceneIsBackgroundOnly) {
  std::string why;
  auto context = testing::offscreen_context(why);
  if (!context) GTEST_SKIP() << "no OpenGL context: " << why;
  RenderOptions options;
  options.hud = false;
  const Image image = context->render(engine::Snapshot{}, laparoscope_camera(), 200, 100, options);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) ASSERT_TRUE(testing::is_background(image.pixel(x, y))) << x << "," << y;
}

TEST(Renderer, BitmapFontDrawsExactlyItsGlyphPixels) {
  std::string why;
  auto context = testing::offscreen_context(why);
  if (!context) GTEST_SKIP() << "no OpenGL context: " << why;
  const std::string text = "LAPKNOT 42 N";
  const int scale = 2;
  std::vector<OverlayQuad> quads;
  append_text(quads, text, 10, 10, scale, {1, 1, 1, 1});
  RenderOptions options;
  options.hud = false;
  context->bind_target(200, 40);
  context->renderer().draw(engine::Snapshot{}, laparoscope_camera(), 200, 40, options);
  context->renderer().draw_overlay(quads, 200, 40);
  const Image image = context->read_target();
  // Integer-aligned quads sampled with GL_NEAREST: each font pixel covers scale x scale screen
  // pixels exactly, so the count of white pixels is known.
  int expected = 0;
  for (char c : text)
    for (auto row : glyph_rows(c)) expected += __builtin_popcount(row) * scale * scale;
  int white = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const auto* p = image.pixel(x, y);
      if (p[0] > 250 && p[1] > 250 && p[2] > 250) ++white;
    }
  EXPECT_GT(expected, 100);
  EXPECT_EQ(white, expected);
}

TEST(Renderer, HudDrawsOverTheScene) {
  std::string why;
  auto context = testing::offscreen_context(why);
  if (!context) GTEST_SKIP() << "no OpenGL context: " << why;
  engine::Snapshot snapshot;
  snapshot.exercise = "knot tying";
  snapshot.instruments[0].present = true;
  snapshot.instruments[0].force = Eigen::Vector3d(0, 0, 2);
  RenderOptions with_hud, without_hud;
  without_hud.hud = false;
  const Image a = context->render(snapshot, laparoscope_camera(), 320, 240, with_hud);
  const Image b = context->render(snapshot, laparoscope_camera(), 320, 240, without_hud);
  int changed = 0;
  for (std::size_t k = 0; k < a.rgba.size(); k += 4) changed += a.rgba[k] != b.rgba[k] || a.rgba[k + 1] != b.rgba[k + 1];
  EXPECT_GT(changed, 200);
}

}  // namespace
}  // namespace lapknot::viewer
