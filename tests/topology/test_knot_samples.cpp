// The synthetic curves themselves: counts, spacing, monotone heights, safe coarsening.
#include "lapknot/topology/knot_samples.hpp"

#include <gtest/gtest.h>

#include "knot_test_support.hpp"
#include "lapknot/topology/knot_classify.hpp"

namespace lapknot::topology {
namespace {

TEST(KnotSamples, ResamplingSpacesEvenly) {
  const auto curve = resampled(torus_knot(2, 3, 400), 50, true);
  ASSERT_EQ(curve.size(), 50u);
  double shortest = 1e9, longest = 0;
  for (std::size_t i = 0; i < curve.size(); ++i) {
    const double d = (curve[i] - curve[(i + 1) % curve.size()]).norm();
    shortest = std::min(shortest, d);
    longest = std::max(longest, d);
  }
  // Even by arc length of the fine polygon; chords of a curved path are a little shorter.
  EXPECT_LT(longest / shortest, 1.2);
  const std::vector<Eigen::Vector3d> line{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}};
  const auto open = resampled(line, 5, false);
  ASSERT_EQ(open.size(), 5u);
  EXPECT_TRUE(open.back().isApprox(Eigen::Vector3d(1, 1, 0)));
  EXPECT_TRUE(open[2].isApprox(Eigen::Vector3d(1, 0, 0)));
}

TEST(KnotSamples, CoarseningKeepsTheKnot) {
  const auto fine = resampled(torus_knot(2, 3, 400), 80, true);
  const auto coarse = coarsened(fine, 9);
  EXPECT_LE(coarse.size(), 12u);  // near the trefoil's stick number 6, but greedy
  EXPECT_EQ(to_string(classify_knot(opened_at_hull(coarse)).type), "overhand");
  EXPECT_EQ(testing::factor_names(classify_knot(opened_at_hull(coarse))), std::vector<std::string>{"3_1"});
}

TEST(KnotSamples, LineLayoutAndTails) {
  const auto thread = tied_along_line({torus_knot(2, 3, 60), torus_knot(2, 3, 60)}, LineLayout{120, 10, 3.0});
  ASSERT_EQ(thread.size(), 120u);
  // Tails point apart along x.
  EXPECT_LT((thread[1] - thread[0]).x(), 0.0 + 1.0);
  EXPECT_LT(thread.front().x(), thread[60].x());
  EXPECT_GT(thread.back().x(), thread[60].x());
}

TEST(KnotSamples, TangledUnknotRisesMonotonically) {
  const auto thread = tangled_unknot(100, 3);
  ASSERT_EQ(thread.size(), 100u);
  for (std::size_t i = 1; i < thread.size(); ++i) EXPECT_GT(thread[i].z(), thread[i - 1].z());
  EXPECT_NEAR(thread.front().head<2>().norm(), 0.0, 1e-12);
  EXPECT_NEAR(thread.back().head<2>().norm(), 0.0, 1e-12);
  for (const auto& p : thread) EXPECT_LE(p.head<2>().norm(), 1.0 + 1e-9);
}

}  // namespace
}  // namespace lapknot::topology
