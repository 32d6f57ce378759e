// Closure at infinity, the broad phase and the crossing test.
#include "lapknot/topology/knot_projection.hpp"

#include <gtest/gtest.h>

#include "lapknot/topology/knot_samples.hpp"
#include "lapknot/topology/knot_strands.hpp"

namespace lapknot::topology {
namespace {

TEST(KnotProjection, ClosureStaysOutsideTheBallOfTheThread) {
  const auto thread = tied_along_line({torus_knot(2, 3, 60)}, LineLayout{120, 20, 3.0});
  const auto closed = closed_at_infinity(thread);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : thread) centroid += p;
  centroid /= static_cast<double>(thread.size());
  double radius = 0;
  for (const auto& p : thread) radius = std::max(radius, (p - centroid).norm());
  // After each end's radial ray, every piece (sampled densely) keeps at least 3 radii away, so it
  // can cross nothing in space and any two such closures are isotopic.
  const std::size_t n = thread.size();
  for (std::size_t k = n; k + 1 < closed.size(); ++k) {
    for (int s = 0; s <= 20; ++s) {
      const Eigen::Vector3d p = closed[k] + (closed[k + 1] - closed[k]) * (s / 20.0);
      EXPECT_GE((p - centroid).norm(), 3.0 * radius * (1 - 1e-12));
    }
  }
  // The rays leave radially: the far points are 3 radii out along (end - centroid).
  EXPECT_NEAR((closed[n] - centroid).norm(), 3.0 * radius, 1e-9 * radius);
  EXPECT_NEAR((closed[n] - centroid).normalized().dot((thread.back() - centroid).normalized()), 1.0, 1e-12);
}

TEST(KnotProjection, BroadPhaseIsFarFromAllPairs) {
  // A long wavy thread: all pairs would be n^2/2 = 500k; the sweep hands over a few per link.
  std::vector<Eigen::Vector3d> thread;
  for (int k = 0; k < 1000; ++k) thread.emplace_back(0.01 * k, 0.05 * std::sin(0.3 * k), 0.05 * std::cos(0.2 * k));
  const ThreadProjection seen = project_thread(thread, {}, Eigen::Vector3d(0.2, 0.3, 1.0));
  EXPECT_LT(seen.candidate_pairs, 10 * static_cast<int>(thread.size()));
  EXPECT_EQ(simplified(seen.code).crossing_count(), 0);
}

TEST(KnotProjection, MarginFlagsCrossingsThroughNodes) {
  // Strand polylines sampled with an even count put both strands' nodes on the crossing point
  // when seen straight along z; tilting the view moves the crossing off the nodes.
  const auto thread = opened_at_hull(strand_polyline({2, {1, 1, 1}, StrandClosure::braid}, 4));
  EXPECT_LT(project_thread(thread, {}, Eigen::Vector3d::UnitZ()).margin, 1e-9);
  EXPECT_GT(project_thread(thread, {}, Eigen::Vector3d(0.05, 0.03, 1.0)).margin, 1e-3);
}

TEST(KnotProjection, CandidateDirectionsAreGeneric) {
  const auto& directions = candidate_projection_directions();
  ASSERT_GE(directions.size(), 4u);
  for (const auto& d : directions) {
    EXPECT_NEAR(d.norm(), 1.0, 1e-12);
    EXPECT_GT(d.cwiseAbs().minCoeff(), 1e-3);  // off every coordinate plane
  }
}

}  // namespace
}  // namespace lapknot::topology
