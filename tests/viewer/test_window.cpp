#include "lapknot/viewer/window.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "gl_support.hpp"

namespace lapknot::viewer {
namespace {

std::unique_ptr<ViewerWindow> open_window(std::string& why, int width, int height) {
  const std::string display = testing::ensure_display();
  if (!display.empty()) {
    why = display;
    return nullptr;
  }
  try {
    WindowSpec spec;
    spec.width = width;
    spec.height = height;
    spec.vsync = false;
    return std::make_unique<ViewerWindow>(spec);
  } catch (const DisplayUnavailable& e) {
    why = e.what();
    return nullptr;
  }
}

TEST(Window, DrawsTheStraightThreadWhereItProjects) {
  std::string why;
  auto window = open_window(why, 640, 480);
  if (!window) GTEST_SKIP() << why;
  window->poll();
  ASSERT_EQ(window->framebuffer_width(), 640);
  ASSERT_EQ(window->framebuffer_height(), 480);
  RenderOptions options;
  options.hud = false;
  window->draw(testing::straight_thread(), testing::straight_thread_camera(), options);
  const Image image = window->read_pixels();
  window->present();
  testing::expect_straight_thread_drawn(image);
}

TEST(Window, LiveViewShowsWhatTheProducerPublishes) {
  std::string why;
  auto window = open_window(why, 320, 240);
  if (!window) GTEST_SKIP() << why;
  engine::SnapshotBuffer buffer;
  std::atomic<bool> stop{false};
  // A producer publishing as fast as it can: the view must draw and never hold it up.
  std::atomic<long> published{0};
  std::thread producer([&] {
    engine::Snapshot s = testing::straight_thread();
    while (!stop.load()) {
      s.t += 1e-3;
      buffer.publish(s);
      ++published;
    }
  });
  // Wait for the first snapshot so that the view's first read is certain to find a fresh one
  // (how many more arrive while it draws depends on scheduling, which a test cannot promise).
  while (published.load() == 0) std::this_thread::yield();
  int frames_left = 20;
  const ViewStats stats = run_live_view(buffer, *window, testing::straight_thread_camera(), nullptr,
                                        [&] { return frames_left-- > 0; });
  stop = true;
  producer.join();
  EXPECT_EQ(stats.frames_drawn, 20);
  EXPECT_GE(stats.fresh_snapshots, 1);
  EXPECT_LE(stats.fresh_snapshots, stats.frames_drawn);
}

TEST(Window, ReplayComposesTheFrameOfTheClockWithItsState) {
  std::vector<engine::Snapshot> frames(3);
  for (int k = 0; k < 3; ++k) frames[k].t = 0.5 * k;
  frames[2].message = "breakage";
  ReplayControls controls({0.0, 0.5, 1.0});
  engine::Snapshot shown;
  controls.update({}, 0.6);
  compose_replay_frame(frames, controls, shown);
  EXPECT_DOUBLE_EQ(shown.t, 0.5);
  EXPECT_EQ(shown.message, "play x1  frame 2/3");
  controls.toggle_pause();
  controls.set_speed(0.5);
  compose_replay_frame(frames, controls, shown);
  EXPECT_EQ(shown.message, "pause x0.5  frame 2/3");
  controls.seek(1.0);
  compose_replay_frame(frames, controls, shown);
  EXPECT_EQ(shown.message, "breakage");  // the frame's own event wins
}

TEST(Window, ReplayRunsUntilToldToStop) {
  std::string why;
  auto window = open_window(why, 320, 240);
  if (!window) GTEST_SKIP() << why;
  // Frame 0 empty, frame 1 the straight thread; the clock starts paused at frame 1.
  std::vector<engine::Snapshot> frames = {engine::Snapshot{}, testing::straight_thread()};
  frames[1].t = 1.0;
  ReplayControls controls({0.0, 1.0});
  controls.seek(1.0);
  controls.toggle_pause();
  int frames_left = 3;
  const ViewStats stats = run_replay_view(frames, *window, testing::straight_thread_camera(), controls,
                                          [&] { return frames_left-- > 0; });
  EXPECT_EQ(stats.frames_drawn, 3);
  EXPECT_EQ(controls.frame(), 1u);  // paused: the clock did not move while it drew
  EXPECT_FALSE(controls.playing());
}

TEST(Window, TheScopeIsPlacedFromTheFirstSnapshotAndDrawsIt) {
  std::string why;
  auto window = open_window(why, 320, 240);
  if (!window) GTEST_SKIP() << why;
  // The straight thread on a pad: the live view places an unplaced scope by default_scope() of
  // the first snapshot it receives, then draws through it (the thread is in the picture).
  engine::Snapshot s = testing::straight_thread();
  s.pad.present = true;
  s.pad.centre = {0, 0, -0.006};
  engine::SnapshotBuffer buffer;
  buffer.publish(s);
  ScopeControls scope;
  ASSERT_FALSE(scope.placed());
  int frames_left = 2;
  const ViewStats stats = run_live_view(buffer, *window, scope, nullptr, [&] { return frames_left-- > 0; });
  EXPECT_EQ(stats.frames_drawn, 2);
  ASSERT_TRUE(scope.placed());
  EXPECT_LT((scope.pose().port - default_scope(s).port).norm(), 1e-12);
  window->draw(s, scope.camera());
  const Image image = window->read_pixels();
  long blue = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) blue += testing::is_thread_colour(image.pixel(x, y));
  EXPECT_GT(blue, 100);
}

}  // namespace
}  // namespace lapknot::viewer
