// The pictures docs/viewer.md shows, taken from a short simulated attempt (the virtual trainee ties
// a square knot on the instrument-tie-long scene) and checked for content: the trainee's scope
// view mid-tie with the HUD, the end-of-attempt HUD with the score and its reasons, and the
// instructor's close-up of the knot. With LAPKNOT_SCREENSHOT_DIR set the PNGs are written there.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "gl_support.hpp"
#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/training/tying.hpp"
#include "lapknot/viewer/scope.hpp"
#include "pictures.hpp"

namespace lapknot::viewer {
namespace {

constexpr int kWidth = 800, kHeight = 450;
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kWholeTie = false;  // ASan+UBSan: the first second only (no knot yet)
#else
constexpr bool kWholeTie = true;
#endif

double thread_fraction(const Image& image) {
  long blue = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) blue += testing::is_thread_colour(image.pixel(x, y));
  return double(blue) / (double(image.width) * image.height);
}

long drawn_pixels(const Image& image) {
  long drawn = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) drawn += !testing::is_background(image.pixel(x, y));
  return drawn;
}

// Pixels inside `line`'s box that differ between the picture with the HUD and without it.
long lit_in(const Image& with, const Image& without, const HudText& line) {
  long lit = 0;
  for (int y = int(line.y); y < int(line.y + line.height) && y < with.height; ++y)
    for (int x = int(line.x); x < int(line.x + line.width) && x < with.width; ++x) {
      const std::uint8_t *a = with.pixel(x, y), *b = without.pixel(x, y);
      lit += a[0] != b[0] || a[1] != b[1] || a[2] != b[2];
    }
  return lit;
}

// A snapshot through the trainee's scope, with and without the HUD, and the HUD's layout.
struct Shot {
  CameraSpec camera;
  Image image, without;
  HudLayout hud;
};

Shot shoot(OffscreenContext& context, const engine::Snapshot& s) {
  Shot shot;
  shot.camera = scope_camera(default_scope(s));
  RenderOptions bare;
  bare.hud = false;
  shot.without = context.render(s, shot.camera, kWidth, kHeight, bare);
  shot.image = context.render(s, shot.camera, kWidth, kHeight);
  shot.hud = context.renderer().last_hud();
  return shot;
}

void save(const Image& image, const char* name) {
  const char* dir = std::getenv("LAPKNOT_SCREENSHOT_DIR");
  if (!dir || !*dir) return;
  std::filesystem::create_directories(dir);
  write_png(image, (std::filesystem::path(dir) / name).string());
}

// One simulated attempt, shared by the tests (the tie takes most of the time).
const cli::ReplayedAttempt& attempt() {
  static const cli::ReplayedAttempt result = [] {
    const std::string root = LAPKNOT_SOURCE_DIR;
    static const curriculum::Curriculum course = curriculum::load_curriculum(root + "/data/curricula/instrument-ties.json");
    const curriculum::Exercise* exercise = course.find("tie-square-knot");
    if (!exercise) throw std::runtime_error("instrument-ties.json has no tie-square-knot");
    training::SessionSpec spec;
    spec.scene_path = exercise->scene_path.string();
    spec.keep_snapshots = true;
    spec.frame_interval = 0.05;
    // The whole square tie: 12 s simulated, about 8 s in Release. Under ASan+UBSan (some 20 times
    // slower) it is cut to its first second, before any knot: the close-up's knot checks are then
    // left out, the rest hold for any frame of the attempt.
    spec.max_duration = kWholeTie ? 30.0 : 1.0;
    const engine::Scene scene = engine::load_scene(spec.scene_path);
    training::TyingPolicy policy(scene, training::parse_throw_plan("square"), training::skill_profile("expert"), 1);
    training::attach_policy(spec, policy);
    return cli::attempt_frames(training::run_session(spec), exercise);
  }();
  return result;
}

// The frame a little after the first throw formed: mid-tie.
const engine::Snapshot& mid_tie(const cli::ReplayedAttempt& a) {
  const auto& events = a.session.knot.tracked_events;
  double t = a.frames.back().t / 2;
  for (const auto& e : events)
    if (e.kind == topology::ThrowEventKind::formed) {
      t = e.time + 0.5;
      break;
    }
  for (const auto& s : a.frames)
    if (s.t >= t) return s;
  return a.frames.back();
}

class Screenshots : public ::testing::Test {
 protected:
  void SetUp() override {
    context_ = testing::offscreen_context(why_);
    if (!context_) GTEST_SKIP() << "no GL context: " << why_;
  }
  std::unique_ptr<OffscreenContext> context_;
  std::string why_;
};

TEST_F(Screenshots, TraineesScopeViewMidTieWithTheHud) {
  const auto& a = attempt();
  ASSERT_GT(a.frames.size(), 10u);
  const engine::Snapshot& s = mid_tie(a);
  ASSERT_FALSE(s.step.empty());
  EXPECT_EQ(s.exercise, "Square knot, instrument tie");
  const auto [camera, image, without, hud] = shoot(*context_, s);
  save(image, "scope-mid-tie.png");

  EXPECT_GT(drawn_pixels(without), kWidth * kHeight / 8) << "the pad and instruments fill much of the view";
  EXPECT_GT(thread_fraction(without), 0.002) << "the thread is visible from the scope";
  // The thread's middle (the knot) is inside the picture.
  Eigen::Vector2d pixel;
  ASSERT_TRUE(project_to_pixel(camera, kWidth, kHeight, s.thread[s.thread.size() / 2], pixel));
  EXPECT_GT(pixel.x(), 0);
  EXPECT_LT(pixel.x(), kWidth);
  EXPECT_GT(pixel.y(), 0);
  EXPECT_LT(pixel.y(), kHeight);
  // Every line of the HUD is drawn where its layout says.
  for (HudRole role : {HudRole::Exercise, HudRole::Step, HudRole::Time, HudRole::ForceLabel}) {
    const HudText* line = hud.find(role);
    ASSERT_TRUE(line) << int(role);
    EXPECT_GT(lit_in(image, without, *line), long(line->text.size()) * 4) << line->text;
  }
  EXPECT_TRUE(hud.bars[0].present && hud.bars[1].present);
  EXPECT_TRUE(hud.bars[0].has_limit);
  EXPECT_FALSE(hud.find(HudRole::Score));
}

TEST_F(Screenshots, TheEndOfTheAttemptShowsTheScoreAndItsReasons) {
  const auto& a = attempt();
  const engine::Snapshot& s = a.frames.back();
  ASSERT_TRUE(s.finished);
  ASSERT_TRUE(a.score.has_value());
  EXPECT_EQ(s.score, a.score->score);
  const auto [camera, image, without, hud] = shoot(*context_, s);
  save(image, "scope-end.png");
  const HudText* score = hud.find(HudRole::Score);
  ASSERT_TRUE(score);
  EXPECT_GT(lit_in(image, without, *score), 40);
  const HudText* reason = hud.find(HudRole::Reason);
  ASSERT_TRUE(reason);
  EXPECT_GT(lit_in(image, without, *reason), 40) << reason->text;
}

TEST_F(Screenshots, TheInstructorsCloseUpFramesTheKnot) {
  const auto& a = attempt();
  const engine::Snapshot& end = a.frames.back();
  const cli::KnotPicture close = cli::knot_picture(end);
  const std::vector<Eigen::Vector3d>& focus = close.focus;
  const CameraSpec camera = framing_camera(focus, CameraView::Top);
  const Image image = context_->render(close.snapshot, camera, kWidth, kHeight, close.options);
  save(image, "knot-close-up.png");
  const Image scope = shoot(*context_, end).image;
  const double close_fraction = thread_fraction(image), scope_fraction = thread_fraction(scope);
  EXPECT_GT(close_fraction, 0) << "the thread is in the close-up";
  // Once there is a knot (the whole tie: square), the close-up is of it, not of the whole thread.
  if (kWholeTie) {
    EXPECT_EQ(to_string(a.session.knot.final.type), "square");
    EXPECT_TRUE(close.knot);
    EXPECT_EQ(close.options.scene.thread_radius_scale, 1.0);  // true size
    EXPECT_GT(close_fraction, 3 * scope_fraction) << "close-up " << close_fraction << ", scope " << scope_fraction;
    EXPECT_GT(close_fraction, 0.03);
  }
  // The knot's points are all in the picture.
  for (const auto& p : focus) {
    Eigen::Vector2d pixel;
    ASSERT_TRUE(project_to_pixel(camera, kWidth, kHeight, p, pixel));
    EXPECT_GE(pixel.x(), 0);
    EXPECT_LE(pixel.x(), kWidth);
    EXPECT_GE(pixel.y(), 0);
    EXPECT_LE(pixel.y(), kHeight);
  }
}

}  // namespace
}  // namespace lapknot::viewer
