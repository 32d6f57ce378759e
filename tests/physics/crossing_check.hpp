#pragma once
// Test-only: did any two non-adjacent links pass through each other between two states, with
// every node moving on a straight line in between? Brute force over link pairs (fine for tests).
#include <cmath>
#include <vector>

#include "lapknot/physics/forces.hpp"

namespace lapknot::physics::testing {

struct PassThrough {
  int link_a = -1, link_b = -1;
  bool found() const { return link_a >= 0; }
};

inline PassThrough find_pass_through(const std::vector<Vec3>& before, const std::vector<Vec3>& after) {
  const int links = static_cast<int>(before.size()) - 1;
  auto at = [&](const std::vector<Vec3>& x0, const std::vector<Vec3>& x1, int i, double f) -> Vec3 {
    return x0[i] + f * (x1[i] - x0[i]);
  };
  // Orientation of the tetrahedron (a0, a1, b0, b1): it changes sign when the two lines pass
  // through each other; then the segments must actually meet at that instant.
  auto volume = [&](int a, int b, double f) {
    const Vec3 a0 = at(before, after, a, f), a1 = at(before, after, a + 1, f);
    const Vec3 b0 = at(before, after, b, f), b1 = at(before, after, b + 1, f);
    return (a1 - a0).cross(b0 - a0).dot(b1 - a0);
  };
  // Link lengths and node motions once per call, not once per pair: the instrument ties check
  // every sub-step of a session (about 10^4 calls of 5,000 pairs each).
  std::vector<double> link_length(static_cast<std::size_t>(links > 0 ? links : 0)), motion(before.size());
  for (int i = 0; i < links; ++i) link_length[i] = (before[i] - before[i + 1]).norm();
  for (std::size_t i = 0; i < before.size(); ++i) motion[i] = (after[i] - before[i]).norm();
  for (int a = 0; a < links; ++a) {
    for (int b = a + 2; b < links; ++b) {
      // Cheap reject: far apart at both ends of the step.
      const double reach = link_length[a] + link_length[b] + motion[a] + motion[b] + motion[a + 1] + motion[b + 1];
      if ((before[a] - before[b]).norm() > reach) continue;
      // Every moment of coplanarity counts, not only a net change of side: the lines can also pass
      // each other beyond the links' ends (a legitimate change of side), so a real pass-through
      // and such a change in one step leave the side as it was. The volume is a cubic in f;
      // sampling it finely brackets each of its roots (two roots closer than 1/64 of the step,
      // a graze, could hide).
      const int samples = 64;
      double previous = volume(a, b, 0);
      for (int k = 1; k <= samples; ++k) {
        double lo = (k - 1.0) / samples, hi = static_cast<double>(k) / samples;
        const double v = volume(a, b, hi);
        if ((previous > 0) != (v > 0) && previous != 0) {
          double vlo = previous;
          for (int it = 0; it < 40; ++it) {
            const double mid = 0.5 * (lo + hi), vm = volume(a, b, mid);
            if ((vm > 0) == (vlo > 0)) lo = mid, vlo = vm; else hi = mid;
          }
          const double f = 0.5 * (lo + hi);
          const auto c = forces::closest_points(at(before, after, a, f), at(before, after, a + 1, f), at(before, after, b, f),
                                                at(before, after, b + 1, f));
          const double scale = (at(before, after, a + 1, f) - at(before, after, a, f)).norm();
          if (c.distance < 1e-6 * scale) return {a, b};
        }
        previous = v;
      }
    }
  }
  return {};
}

}  // namespace lapknot::physics::testing
