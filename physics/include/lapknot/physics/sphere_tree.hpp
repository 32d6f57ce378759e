#pragma once
// The thread's bounding-sphere hierarchy, exactly as the seed paper's section III.
//
// One leaf sphere per link; the tree is built once, bottom-up, by bounding pairs of successive
// spheres, so its topology never changes while the thread deforms. Each step refit() recomputes
// centres and radii bottom-up in O(n). find_self_pairs() is the paper's FindCollision(T, T): it
// descends pairs of intersecting spheres and keeps leaf pairs that are neither the same link nor
// neighbours. Written without recursion or allocation (an explicit fixed stack) so it can run in the
// haptic step; the self test descends (A, A) as (left, left), (right, right), (left, right), which
// finds each unordered pair once instead of twice as the literal (T, T) recursion would.
#include <Eigen/Core>
#include <span>
#include <utility>
#include <vector>

namespace lapknot::physics {

struct LinkPair {
  int a, b;  // link indices, a < b
  bool operator==(const LinkPair&) const = default;
};

class SphereTree {
 public:
  SphereTree() = default;
  explicit SphereTree(int leaf_count);

  int leaf_count() const { return leaf_count_; }
  int node_count() const { return static_cast<int>(nodes_.size()); }

  // Leaf spheres must be set (set_leaf) before refit().
  void set_leaf(int leaf, const Eigen::Vector3d& centre, double radius) {
    nodes_[leaf].centre = centre;
    nodes_[leaf].radius = radius;
  }
  void refit();

  // Appends every intersecting leaf pair with b - a > skip to pairs (capacity is kept, so once
  // warmed up this allocates nothing). skip = 1 is the paper's rule: not the same link, not
  // neighbours. A thread finer than its diameter needs a larger skip (links a few apart along the
  // thread are always within a diameter of each other without being in contact).
  void find_self_pairs(std::vector<LinkPair>& pairs, int skip = 1) const;

  const Eigen::Vector3d& centre(int node) const { return nodes_[node].centre; }
  double radius(int node) const { return nodes_[node].radius; }
  int root() const { return static_cast<int>(nodes_.size()) - 1; }

 private:
  struct Node {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double radius = 0;
    int left = -1, right = -1;  // children (-1 for a leaf)
    int first_leaf = 0, last_leaf = 0;
  };
  bool overlap(int a, int b) const {
    const double r = nodes_[a].radius + nodes_[b].radius;
    return (nodes_[a].centre - nodes_[b].centre).squaredNorm() <= r * r;
  }
  int leaf_count_ = 0;
  std::vector<Node> nodes_;  // leaves first, then each level; children always precede parents
  mutable std::vector<std::pair<int, int>> stack_;
};

}  // namespace lapknot::physics
