#include "lapknot/viewer/hud.hpp"

#include <gtest/gtest.h>

#include "lapknot/viewer/coaching.hpp"

namespace lapknot::viewer {
namespace {

// A mid-tie snapshot with everything the trainee's display shows.
engine::Snapshot mid_tie() {
  engine::Snapshot s;
  s.exercise = "Surgeon's knot, instrument tie";
  s.step = step_text({{2, true}, {1, false}, {1, true}}, 1);
  s.elapsed = 72;
  s.target_time = 112;
  s.knot_summary = "double (right)";
  s.force_limit = 8;
  for (int k = 0; k < 2; ++k) s.instruments[std::size_t(k)].present = true;
  s.instruments[0].force = Eigen::Vector3d(0, 0, 2.0);
  s.instruments[1].force = Eigen::Vector3d(0, 6.0, 0);
  return s;
}

engine::Snapshot finished() {
  engine::Snapshot s = mid_tie();
  s.finished = true;
  s.score = 41.5;
  s.passed = false;
  s.score_reasons = {"time 131 s > 112 s", "left.tremor 0.3 mm > 0.1 mm",
                     "a very long reason that keeps going and going so that it cannot fit on one line of an "
                     "800 pixel wide window at any legible size, nor on a 1280 pixel one, since it goes on for well over two "
                     "hundred and fifty characters of five by seven pixel capitals"};
  return s;
}

void expect_inside(const HudLayout& layout, int width, int height) {
  for (std::size_t k = 0; k < layout.text_count; ++k) {
    const HudText& t = layout.texts[k];
    EXPECT_GE(t.x, 0) << t.text;
    EXPECT_LE(t.x + t.width, float(width)) << t.text << " at " << width << "x" << height;
    EXPECT_GE(t.y, 0) << t.text;
    EXPECT_LE(t.y + t.height, float(height)) << t.text;
    EXPECT_NEAR(t.width, text_width(t.text, t.scale), 1e-3);
  }
}

TEST(Coaching, StepsSayWhichThrowAndWhichWay) {
  const std::vector<CoachThrow> surgeon{{2, true}, {1, false}};
  EXPECT_EQ(step_text(surgeon, 0), "throw 1 of 2: wrap twice round the left jaws, pull the tail through");
  EXPECT_EQ(step_text(surgeon, 1), "throw 2 of 2: wrap once the other way, pull the tail through");
  EXPECT_EQ(step_text(surgeon, 2), "knot tied: let go of the tails");
  EXPECT_EQ(step_text({{1, true}, {1, true}}, 1), "throw 2 of 2: wrap once the same way, pull the tail through");
  EXPECT_EQ(step_text({}, 0), "");
}

TEST(Hud, ClockReadsAsMinutesAndSeconds) {
  EXPECT_EQ(format_clock(72.4), "1:12");
  EXPECT_EQ(format_clock(112), "1:52");
  EXPECT_EQ(format_clock(5), "0:05");
  EXPECT_EQ(format_clock(3723), "1:02:03");
  EXPECT_EQ(format_clock(-3), "0:00");
}

TEST(Hud, EveryLineOfTheTraineesDisplayIsThereAndFits) {
  for (auto [w, h] : {std::pair{1280, 720}, std::pair{800, 600}, std::pair{800, 450}}) {
    HudLayout layout;
    layout_hud(mid_tie(), w, h, layout);
    ASSERT_TRUE(layout.find(HudRole::Exercise));
    EXPECT_EQ(layout.find(HudRole::Exercise)->text, "Surgeon's knot, instrument tie");
    ASSERT_TRUE(layout.find(HudRole::Step));
    EXPECT_EQ(layout.find(HudRole::Step)->text.substr(0, 12), "throw 2 of 3");
    ASSERT_TRUE(layout.find(HudRole::Time));
    EXPECT_EQ(layout.find(HudRole::Time)->text, "1:12 / target 1:52");
    ASSERT_TRUE(layout.find(HudRole::Throws));
    EXPECT_EQ(layout.find(HudRole::Throws)->text, "throws: double (right)");
    ASSERT_TRUE(layout.find(HudRole::ForceLabel, 0));
    ASSERT_TRUE(layout.find(HudRole::ForceLabel, 1));
    EXPECT_EQ(layout.find(HudRole::ForceLabel, 1)->text, "right 6.0 N  (limit 8 N)");
    EXPECT_FALSE(layout.find(HudRole::Score));  // not finished: no score yet
    expect_inside(layout, w, h);
    // Lines do not overlap each other.
    for (std::size_t a = 0; a < layout.text_count; ++a)
      for (std::size_t b = a + 1; b < layout.text_count; ++b) {
        const HudText &p = layout.texts[a], &q = layout.texts[b];
        const bool apart = p.x + p.width <= q.x || q.x + q.width <= p.x || p.y + p.height <= q.y || q.y + q.height <= p.y;
        EXPECT_TRUE(apart) << "'" << p.text << "' overlaps '" << q.text << "' at " << w << "x" << h;
      }
  }
}

TEST(Hud, TimeTurnsRedPastTheTarget) {
  engine::Snapshot s = mid_tie();
  HudLayout layout;
  layout_hud(s, 1280, 720, layout);
  EXPECT_EQ(layout.find(HudRole::Time)->rgba[1], 1.0f);  // white
  s.elapsed = 113;
  layout_hud(s, 1280, 720, layout);
  EXPECT_LT(layout.find(HudRole::Time)->rgba[1], 0.5f);  // red
  s.target_time = 0;
  layout_hud(s, 1280, 720, layout);
  EXPECT_EQ(layout.find(HudRole::Time)->text, "1:53");
}

TEST(Hud, ForceBarsAreProportionalWithTheLimitMarkedWhereItIs) {
  const engine::Snapshot s = mid_tie();
  HudLayout layout;
  layout_hud(s, 1280, 720, layout);
  for (int k = 0; k < 2; ++k) {
    const HudBar& bar = layout.bars[std::size_t(k)];
    ASSERT_TRUE(bar.present);
    EXPECT_EQ(bar.full_scale, kForceBarFullScale);  // an 8 N limit fits the 10 N scale
    EXPECT_NEAR((bar.fill_x1 - bar.x) / bar.width, s.instruments[std::size_t(k)].force.norm() / 10.0, 1e-5);
    ASSERT_TRUE(bar.has_limit);
    EXPECT_NEAR(bar.limit_x, bar.x + 0.8f * bar.width, 1e-3);
  }
  EXPECT_LT(layout.bars[0].x + layout.bars[0].width, 640);  // left instrument left
  EXPECT_GT(layout.bars[1].x, 640);
  // 6 N: past the 5 N display threshold, not past the 8 N limit: red by the display threshold.
  EXPECT_GT(layout.bars[1].fill_rgba[0], 0.9f);
  EXPECT_GT(layout.bars[0].fill_rgba[1], 0.8f);  // 2 N green

  // A 31 N breaking load: the scale grows to hold it, the mark sits at 31 / 38.75.
  engine::Snapshot thread = s;
  thread.force_limit = 31;
  layout_hud(thread, 1280, 720, layout);
  const HudBar& bar = layout.bars[0];
  EXPECT_DOUBLE_EQ(bar.full_scale, 1.25 * 31);
  EXPECT_NEAR(bar.limit_x, bar.x + 0.8f * bar.width, 1e-3);
  EXPECT_NEAR((bar.fill_x1 - bar.x) / bar.width, 2.0 / (1.25 * 31), 1e-5);
  // Without a limit nothing is marked.
  thread.force_limit = 0;
  layout_hud(thread, 1280, 720, layout);
  EXPECT_FALSE(layout.bars[0].has_limit);
  // The quads carry the same geometry: the limit mark is a white quad centred on limit_x.
  layout_hud(s, 1280, 720, layout);
  std::vector<OverlayQuad> quads;
  hud_quads(layout, quads);
  int marks = 0;
  for (const auto& q : quads)
    if (q.r == 1 && q.g == 1 && q.b == 1 && q.x1 - q.x0 < 4 && q.y1 - q.y0 > layout.bars[0].height) {
      EXPECT_TRUE(std::abs((q.x0 + q.x1) / 2 - layout.bars[0].limit_x) < 1e-3 ||
                  std::abs((q.x0 + q.x1) / 2 - layout.bars[1].limit_x) < 1e-3);
      ++marks;
    }
  EXPECT_EQ(marks, 2);
}

TEST(Hud, TheEndShowsTheScoreWithItsReasonsInsideTheWindow) {
  for (auto [w, h] : {std::pair{1280, 720}, std::pair{800, 600}, std::pair{800, 450}}) {
    HudLayout layout;
    layout_hud(finished(), w, h, layout);
    ASSERT_TRUE(layout.find(HudRole::Score));
    EXPECT_EQ(layout.find(HudRole::Score)->text, "score 42 / 100: not passed");
    ASSERT_TRUE(layout.find(HudRole::Reason, 1)) << w << "x" << h;
    EXPECT_EQ(layout.find(HudRole::Reason, 0)->text, "time 131 s > 112 s");
    ASSERT_TRUE(layout.find(HudRole::Reason, 2));
    const std::string& cut = layout.find(HudRole::Reason, 2)->text;
    EXPECT_EQ(cut.substr(cut.size() - 2), "..");  // too long for any window here: cut, not off-screen
    EXPECT_TRUE(layout.panel);
    for (std::size_t k = 0; k < layout.text_count; ++k) {
      const HudText& t = layout.texts[k];
      if (t.role != HudRole::Reason && t.role != HudRole::Score) continue;
      EXPECT_GE(t.x, layout.panel_x0);
      EXPECT_LE(t.x + t.width, layout.panel_x1);
      EXPECT_LE(t.y + t.height, layout.panel_y1);
      EXPECT_LT(t.y + t.height, layout.bars[0].y - layout.bars[0].height);  // above the force bars
    }
    expect_inside(layout, w, h);
  }
}

TEST(Hud, ShowsTextOnlyForWhatTheSnapshotHas) {
  engine::Snapshot s;
  HudLayout layout;
  layout_hud(s, 800, 600, layout);
  EXPECT_EQ(layout.text_count, 1u);  // the clock only
  EXPECT_FALSE(layout.bars[0].present || layout.bars[1].present);
  s.message = "SLIP";
  std::vector<OverlayQuad> quads;
  layout_hud(s, 800, 600, layout, quads);
  ASSERT_TRUE(layout.find(HudRole::Message));
  EXPECT_NEAR(layout.find(HudRole::Message)->x + layout.find(HudRole::Message)->width / 2, 400, 1e-3);
  EXPECT_EQ(quads.size(), 4u + 4u);  // "0:00" and "SLIP"
}

}  // namespace
}  // namespace lapknot::viewer
