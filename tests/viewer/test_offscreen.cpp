#include "lapknot/viewer/offscreen.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "../physics/physics_scenes.hpp"
#include "gl_support.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::viewer {
namespace {

std::filesystem::path temp_file(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("lapknot_viewer_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

engine::Snapshot overhand_knot() {
  // A loose overhand knot 3 cm across in 3-0 suture (0.3 mm).
  return snapshot_from_points(physics::testing::overhand_polyline(0.005, 0.02), 0.3e-3);
}

TEST(Offscreen, KnotPngIsNotBlankAndDiffersFromAnEmptyScene) {
  std::string why;
  auto context = testing::offscreen_context(why);
  if (!context) GTEST_SKIP() << "no OpenGL context: " << why;
  const engine::Snapshot knot = overhand_knot();
  const CameraSpec camera = framing_camera(knot.thread, CameraView::Top);
  const auto knot_path = temp_file("knot.png"), empty_path = temp_file("empty.png");
  write_png(context->render(knot, camera, 320, 240), knot_path.string());
  write_png(context->render(engine::Snapshot{}, camera, 320, 240), empty_path.string());

  const Image knot_image = read_png(knot_path.string()), empty_image = read_png(empty_path.string());
  ASSERT_EQ(knot_image.width, 320);
  ASSERT_EQ(knot_image.height, 240);
  ASSERT_EQ(empty_image.rgba.size(), knot_image.rgba.size());
  int thread = 0, different = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      thread += testing::is_thread_colour(knot_image.pixel(x, y));
      different += !std::equal(knot_image.pixel(x, y), knot_image.pixel(x, y) + 4, empty_image.pixel(x, y));
    }
  // The framed knot's centre line runs well over 400 px and its tube is about 3 px wide here, so
  // it covers over 1200 px (measured: 1.4 % of the image); grazing edges may shade some of them
  // out of "blue", so a third of that is required. An empty scene has no blue at all.
  EXPECT_GT(thread, 400);
  EXPECT_GE(different, thread);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) ASSERT_FALSE(testing::is_thread_colour(empty_image.pixel(x, y)));
  std::filesystem::remove_all(knot_path.parent_path());
}

TEST(Offscreen, ClosingOneContextLeavesAnotherWorking) {
  std::string why;
  auto first = testing::offscreen_context(why);
  if (!first) GTEST_SKIP() << "no OpenGL context: " << why;
  auto second = testing::offscreen_context(why);
  ASSERT_TRUE(second) << why;
  first.reset();
  second->make_current();
  RenderOptions options;
  options.hud = false;
  testing::expect_straight_thread_drawn(
      second->render(testing::straight_thread(), testing::straight_thread_camera(), 640, 480, options));
}

TEST(Offscreen, PngRoundTripIsLossless) {
  Image image;
  image.width = 7;
  image.height = 3;
  for (int k = 0; k < 7 * 3 * 4; ++k) image.rgba.push_back(std::uint8_t(k * 37 % 256));
  const auto path = temp_file("roundtrip.png");
  write_png(image, path.string());
  const Image back = read_png(path.string());
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.height, 3);
  EXPECT_EQ(back.rgba, image.rgba);
  std::filesystem::remove_all(path.parent_path());
}

TEST(Offscreen, UnwritablePathAndNonPngAreInputErrors) {
  Image image;
  image.width = image.height = 1;
  image.rgba = {0, 0, 0, 255};
  EXPECT_THROW(write_png(image, "/nonexistent-dir/x.png"), InputError);
  const auto path = temp_file("not-a.png");
  { std::FILE* f = std::fopen(path.string().c_str(), "w"); std::fputs("hello", f); std::fclose(f); }
  EXPECT_THROW(read_png(path.string()), InputError);
  EXPECT_THROW(read_png("/nonexistent-dir/x.png"), InputError);
  std::filesystem::remove_all(path.parent_path());
}

TEST(Offscreen, RenderPngWritesTheRequestedSize) {
  const std::string display = testing::ensure_display();
  const auto path = temp_file("render.png");
  try {
    render_png(overhand_knot(), framing_camera(overhand_knot().thread, CameraView::Side), 160, 90, path.string());
  } catch (const DisplayUnavailable& e) {
    GTEST_SKIP() << e.what();
  }
  const Image image = read_png(path.string());
  EXPECT_EQ(image.width, 160);
  EXPECT_EQ(image.height, 90);
  std::filesystem::remove_all(path.parent_path());
}

TEST(Offscreen, HiddenGlfwBackendRendersTheSameThread) {
  // The fallback path (no EGL surfaceless): forced, it must draw the known scene as well.
  if (!testing::ensure_display().empty()) GTEST_SKIP() << testing::ensure_display();
  setenv("LAPKNOT_VIEWER_BACKEND", "glfw", 1);
  std::unique_ptr<OffscreenContext> context;
  try {
    context = std::make_unique<OffscreenContext>();
  } catch (const DisplayUnavailable& e) {
    unsetenv("LAPKNOT_VIEWER_BACKEND");
    GTEST_SKIP() << e.what();
  }
  unsetenv("LAPKNOT_VIEWER_BACKEND");
  EXPECT_EQ(context->backend(), "glfw-hidden");
  RenderOptions options;
  options.hud = false;
  testing::expect_straight_thread_drawn(
      context->render(testing::straight_thread(), testing::straight_thread_camera(), 640, 480, options));
}

}  // namespace
}  // namespace lapknot::viewer
