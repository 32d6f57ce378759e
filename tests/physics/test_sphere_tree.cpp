#include "lapknot/physics/sphere_tree.hpp"
#include "lapknot/common/error.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

using lapknot::physics::LinkPair;
using lapknot::physics::SphereTree;

namespace {
// A random walk of links, curled so that it meets itself often.
std::vector<Eigen::Vector3d> random_curve(int nodes, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(nodes));
  Eigen::Vector3d dir(1, 0, 0);
  for (int i = 1; i < nodes; ++i) {
    dir = (dir + 0.6 * Eigen::Vector3d(g(rng), g(rng), g(rng))).normalized();
    x[i] = x[i - 1] + dir;
  }
  return x;
}
}  // namespace

TEST(SphereTree, FindsExactlyTheOverlappingNonNeighbourLeafPairs) {
  for (int links : {1, 2, 3, 7, 64, 119, 250}) {
    const auto x = random_curve(links + 1, static_cast<unsigned>(links));
    SphereTree tree(links);
    std::vector<Eigen::Vector3d> centre(links);
    std::vector<double> radius(links);
    for (int i = 0; i < links; ++i) {
      centre[i] = 0.5 * (x[i] + x[i + 1]);
      radius[i] = 0.5 * (x[i + 1] - x[i]).norm() + 0.3;
      tree.set_leaf(i, centre[i], radius[i]);
    }
    tree.refit();
    std::vector<LinkPair> found;
    tree.find_self_pairs(found);
    std::vector<LinkPair> expected;  // brute force, as the reference
    for (int a = 0; a < links; ++a)
      for (int b = a + 2; b < links; ++b)
        if ((centre[a] - centre[b]).norm() <= radius[a] + radius[b]) expected.push_back({a, b});
    auto order = [](const LinkPair& p, const LinkPair& q) { return p.a != q.a ? p.a < q.a : p.b < q.b; };
    std::sort(found.begin(), found.end(), order);
    EXPECT_EQ(found, expected) << links << " links";
  }
}

TEST(SphereTree, EveryParentEnclosesItsLeavesAfterRefit) {
  const auto x = random_curve(101, 9);
  SphereTree tree(100);
  for (int i = 0; i < 100; ++i) tree.set_leaf(i, 0.5 * (x[i] + x[i + 1]), 0.5 + 0.1 * (i % 3));
  tree.refit();
  const int root = tree.root();
  for (int i = 0; i < 100; ++i) {
    EXPECT_LE((tree.centre(i) - tree.centre(root)).norm() + tree.radius(i), tree.radius(root) * (1 + 1e-12));
  }
}

TEST(SphereTree, ATreeWithoutLeavesIsABugError) {
  // Issue 27: an assert compiled out in Release, so SphereTree(0) built a tree with no root.
  EXPECT_THROW(SphereTree(0), lapknot::BugError);
  EXPECT_EQ(SphereTree(1).root(), 0);
}
