// The throw sequence read from frames of an attempt, built from synthetic snapshots of a knot
// being tied throw by throw.
#include "lapknot/topology/knot_throws.hpp"

#include <gtest/gtest.h>

#include "lapknot/topology/knot_samples.hpp"
#include "lapknot/topology/knot_strands.hpp"

namespace lapknot::topology {
namespace {

using Curve = std::vector<Eigen::Vector3d>;
Curve right_throw() { return torus_knot(2, 3, 60); }
Curve left_throw() { return mirror_image(right_throw()); }
Curve right_double() { return mirror_image(strand_polyline(rational_knot_word({3, 2}), 5)); }
Curve straight() {
  Curve line;
  for (int k = 0; k < 120; ++k) line.emplace_back(0.01 * k, 0.0, 0.0);
  return line;
}

// Feeds `frames` copies of each stage, 10 ms apart.
ThrowTracker run(const std::vector<Curve>& stages, int frames = 4) {
  ThrowTracker tracker;
  double t = 0.0;
  for (const Curve& stage : stages) {
    for (int k = 0; k < frames; ++k, t += 0.01) tracker.add_frame(t, stage);
  }
  return tracker;
}

TEST(KnotThrows, SquareIsTwoAlternatingSingles) {
  const ThrowTracker tracker = run({straight(), tied_along_line({right_throw()}), tied_along_line({right_throw(), left_throw()})});
  ASSERT_EQ(tracker.throws().size(), 2u);
  EXPECT_EQ(tracker.throws()[0].wraps, 1);
  EXPECT_EQ(to_string(tracker.throws()[0].sense), "right");
  EXPECT_FALSE(tracker.throws()[0].alternates);
  EXPECT_EQ(to_string(tracker.throws()[1].sense), "left");
  EXPECT_TRUE(tracker.throws()[1].alternates);
  // The second throw completed when the third stage began (t = 0.08 s), once it had held for 3 frames.
  EXPECT_NEAR(tracker.throws()[1].time, 0.08, 1e-9);
  EXPECT_EQ(to_string(tracker.current().type), "square");
  EXPECT_EQ(tracker.summary(), "first throw single (right); second throw single, alternating: square");
}

TEST(KnotThrows, GrannyIsSaidSo) {
  const ThrowTracker tracker = run({tied_along_line({left_throw()}), tied_along_line({left_throw(), left_throw()})});
  ASSERT_EQ(tracker.throws().size(), 2u);
  EXPECT_FALSE(tracker.throws()[1].alternates);
  EXPECT_EQ(tracker.summary(), "first throw single (left); second throw single, same hand: granny");
}

TEST(KnotThrows, SurgeonAndFlsKnots) {
  const ThrowTracker surgeon = run({tied_along_line({right_double()}), tied_along_line({right_double(), left_throw()})});
  ASSERT_EQ(surgeon.throws().size(), 2u);
  EXPECT_EQ(surgeon.throws()[0].wraps, 2);
  EXPECT_EQ(to_string(surgeon.throws()[0].sense), "right");
  EXPECT_TRUE(surgeon.throws()[1].alternates);
  EXPECT_EQ(to_string(surgeon.current().type), "surgeon");

  const ThrowTracker fls = run({tied_along_line({right_double()}), tied_along_line({right_double(), left_throw()}),
                                tied_along_line({right_double(), left_throw(), right_throw()})});
  ASSERT_EQ(fls.throws().size(), 3u);
  EXPECT_TRUE(fls.throws()[1].alternates);
  EXPECT_TRUE(fls.throws()[2].alternates);
  EXPECT_EQ(to_string(fls.current().type), "fls-intracorporeal");
  EXPECT_EQ(fls.summary(), "first throw double (right); second throw single, alternating; third throw single, alternating: fls-intracorporeal");
}

TEST(KnotThrows, SecondWrapUpgradesTheThrow) {
  const ThrowTracker tracker = run({tied_along_line({right_throw()}), tied_along_line({right_double()})});
  ASSERT_EQ(tracker.throws().size(), 1u);
  EXPECT_EQ(tracker.throws()[0].wraps, 2);
  EXPECT_EQ(tracker.throws()[0].factor, "5_2");
}

TEST(KnotThrows, TransientsAreIgnoredAndUndoneThrowsNoted) {
  ThrowTracker tracker;
  const Curve one = tied_along_line({right_throw()});
  const Curve two = tied_along_line({right_throw(), left_throw()});
  double t = 0;
  for (int k = 0; k < 4; ++k) tracker.add_frame(t += 0.01, one);
  tracker.add_frame(t += 0.01, two);  // two frames only: below stable_frames = 3
  tracker.add_frame(t += 0.01, two);
  for (int k = 0; k < 4; ++k) tracker.add_frame(t += 0.01, one);
  EXPECT_EQ(tracker.throws().size(), 1u);
  EXPECT_TRUE(tracker.notes().empty());
  for (int k = 0; k < 4; ++k) tracker.add_frame(t += 0.01, straight());
  EXPECT_TRUE(tracker.throws().empty());
  ASSERT_EQ(tracker.notes().size(), 1u);
  EXPECT_NE(tracker.notes()[0].find("undone"), std::string::npos);
  EXPECT_EQ(tracker.frames(), 14);
}

TEST(KnotThrows, NonThrowKnotsAreNoted) {
  const ThrowTracker tracker = run({tied_along_line({strand_polyline(rational_knot_word({2, 2}), 5)})});
  EXPECT_TRUE(tracker.throws().empty());
  ASSERT_EQ(tracker.notes().size(), 1u);
  EXPECT_NE(tracker.notes()[0].find("not a sequence of throws"), std::string::npos);
  EXPECT_EQ(tracker.summary(), "no throws recognised: figure-eight");
  const ThrowTracker unknown = run({opened_at_hull(torus_knot(3, 4, 150))});
  ASSERT_EQ(unknown.notes().size(), 1u);
  EXPECT_NE(unknown.notes()[0].find("not in the knot table"), std::string::npos);
  EXPECT_EQ(throw_wraps("7_2*"), 3);
  EXPECT_EQ(throw_wraps("4_1"), 0);
}

}  // namespace
}  // namespace lapknot::topology
