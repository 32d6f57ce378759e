#include "lapknot/viewer/hud.hpp"

#include <gtest/gtest.h>

namespace lapknot::viewer {
namespace {

// The fill of a force bar is the only quad of its colour and the bar's track is the quad just
// before it; both are found by colour.
const OverlayQuad* find_by_colour(const std::vector<OverlayQuad>& quads, float r, float g, float b) {
  for (const auto& q : quads)
    if (q.r == r && q.g == g && q.b == b) return &q;
  return nullptr;
}

TEST(Hud, ForceBarFillIsProportionalAndColouredByThreshold) {
  engine::Snapshot s;
  s.instruments[0].present = true;
  s.instruments[0].force = Eigen::Vector3d(0, 0, 2.0);  // 2 N: green, 20 % of full scale
  std::vector<OverlayQuad> quads;
  layout_hud(s, 1280, 720, quads);
  const OverlayQuad* track = find_by_colour(quads, 0.25f, 0.25f, 0.25f);
  const OverlayQuad* fill = find_by_colour(quads, 0.3f, 0.9f, 0.35f);
  ASSERT_TRUE(track && fill);
  EXPECT_NEAR((fill->x1 - fill->x0) / (track->x1 - track->x0), 2.0 / kForceBarFullScale, 1e-5);
  EXPECT_LT(track->x1, 640);  // the left instrument's bar is on the left

  s.instruments[0].force = Eigen::Vector3d(6.0, 0, 0);  // above the danger threshold: red
  layout_hud(s, 1280, 720, quads);
  EXPECT_TRUE(find_by_colour(quads, 1.0f, 0.2f, 0.15f));
  s.instruments[0].force = Eigen::Vector3d(50.0, 0, 0);  // saturates at full scale
  layout_hud(s, 1280, 720, quads);
  fill = find_by_colour(quads, 1.0f, 0.2f, 0.15f);
  track = find_by_colour(quads, 0.25f, 0.25f, 0.25f);
  ASSERT_TRUE(fill && track);
  EXPECT_FLOAT_EQ(fill->x1, track->x1);
}

TEST(Hud, ShowsTextOnlyForWhatTheSnapshotHas) {
  engine::Snapshot s;
  std::vector<OverlayQuad> quads;
  layout_hud(s, 800, 600, quads);
  const std::size_t bare = quads.size();  // elapsed time only
  EXPECT_GT(bare, 0u);
  s.message = "SLIP";
  layout_hud(s, 800, 600, quads);
  EXPECT_EQ(quads.size(), bare + 4);
  const OverlayQuad* amber = find_by_colour(quads, 1.0f, 0.75f, 0.1f);
  ASSERT_TRUE(amber);
  s.knot_summary = "double";
  s.instruments[1].present = true;
  layout_hud(s, 800, 600, quads);
  EXPECT_GT(quads.size(), bare + 4 + 6 + 4);  // "knot: double" and the right bar with its label
  for (const auto& q : quads) {
    EXPECT_GE(q.x0, 0);
    EXPECT_LE(q.x1, 800);
    EXPECT_GE(q.y0, 0);
    EXPECT_LE(q.y1, 600);
  }
}

}  // namespace
}  // namespace lapknot::viewer
