#include "lapknot/physics/sphere_tree.hpp"

#include <cmath>

#include "lapknot/common/error.hpp"

namespace lapknot::physics {

SphereTree::SphereTree(int leaf_count) : leaf_count_(leaf_count) {
  LAPKNOT_DEMAND(leaf_count >= 1, "SphereTree needs at least one leaf");
  nodes_.resize(static_cast<std::size_t>(leaf_count));
  for (int i = 0; i < leaf_count; ++i) nodes_[i].first_leaf = nodes_[i].last_leaf = i;
  // Bottom-up: pair successive spheres of one level into the next; an odd one out is carried up
  // by pairing it at the next level.
  std::vector<int> level(static_cast<std::size_t>(leaf_count));
  for (int i = 0; i < leaf_count; ++i) level[i] = i;
  while (level.size() > 1) {
    std::vector<int> next;
    for (std::size_t i = 0; i + 1 < level.size(); i += 2) {
      Node parent;
      parent.left = level[i];
      parent.right = level[i + 1];
      parent.first_leaf = nodes_[parent.left].first_leaf;
      parent.last_leaf = nodes_[parent.right].last_leaf;
      nodes_.push_back(parent);
      next.push_back(static_cast<int>(nodes_.size()) - 1);
    }
    if (level.size() % 2 == 1) next.push_back(level.back());
    level = std::move(next);
  }
  // Depth of the descent stack is bounded by pairs of ancestors: 4 per level is plenty.
  stack_.reserve(static_cast<std::size_t>(8 * (std::log2(leaf_count + 1) + 2) * 4));
}

void SphereTree::refit() {
  for (std::size_t n = static_cast<std::size_t>(leaf_count_); n < nodes_.size(); ++n) {
    Node& p = nodes_[n];
    const Node& l = nodes_[p.left];
    const Node& r = nodes_[p.right];
    const Eigen::Vector3d d = r.centre - l.centre;
    const double dist = d.norm();
    if (dist + r.radius <= l.radius) {
      p.centre = l.centre;
      p.radius = l.radius;
    } else if (dist + l.radius <= r.radius) {
      p.centre = r.centre;
      p.radius = r.radius;
    } else {
      // Smallest sphere enclosing both: on the centre line, touching both far sides.
      p.radius = 0.5 * (dist + l.radius + r.radius);
      p.centre = l.centre + d * ((p.radius - l.radius) / dist);
    }
  }
}

void SphereTree::find_self_pairs(std::vector<LinkPair>& pairs, int skip) const {
  // Entries (a, b): a == b means "self test of a", otherwise "a against b".
  stack_.clear();
  stack_.emplace_back(root(), root());
  while (!stack_.empty()) {
    auto [a, b] = stack_.back();
    stack_.pop_back();
    const Node& na = nodes_[a];
    if (a == b) {
      if (na.left < 0) continue;
      // A subtree spanning no more than skip + 1 links has no pair far enough apart.
      if (na.last_leaf - na.first_leaf <= skip) continue;
      stack_.emplace_back(na.left, na.right);
      stack_.emplace_back(na.right, na.right);
      stack_.emplace_back(na.left, na.left);
      continue;
    }
    const Node& nb = nodes_[b];
    if (!overlap(a, b)) continue;
    const bool a_leaf = na.left < 0, b_leaf = nb.left < 0;
    if (a_leaf && b_leaf) {
      const int la = std::min(na.first_leaf, nb.first_leaf), lb = std::max(na.first_leaf, nb.first_leaf);
      if (lb - la > skip) pairs.push_back({la, lb});
      continue;
    }
    // Descend the larger (higher) sphere, as the paper's switch of T1 and T2.
    const bool split_a = !a_leaf && (b_leaf || na.radius >= nb.radius);
    if (split_a) {
      stack_.emplace_back(na.right, b);
      stack_.emplace_back(na.left, b);
    } else {
      stack_.emplace_back(a, nb.right);
      stack_.emplace_back(a, nb.left);
    }
  }
}

}  // namespace lapknot::physics
