#pragma once
// Test-only: the knots, starts and checks of the jam tests (issue 30).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ostream>
#include <string>
#include <vector>

#include "lapknot/topology/knot_samples.hpp"
#include "jam_pull.hpp"

namespace lapknot::knots_testing {

struct KnotCase {
  std::string name;       // the classifier's surgical name
  std::vector<int> word;  // braid word (knot_samples.hpp: braid_closure)
  int strands;
};

// Square = 3_1 # 3_1*, granny = 3_1 # 3_1, surgeon's = 5_2 # 3_1* (docs/knots.md): a connected
// sum of braids is the second word shifted onto the next strands. 5_2 is the closure of
// s1^3 s2 s1^-1 s2, the figure-eight of (s1 s2^-1)^2.
inline const std::vector<KnotCase> kKnots = {
    {"overhand", {1, 1, 1}, 2},
    {"figure-eight", {1, -2, 1, -2}, 3},
    {"square", {1, 1, 1, -2, -2, -2}, 3},
    {"granny", {1, 1, 1, 2, 2, 2}, 3},
    {"surgeon", {1, 1, 1, 2, -1, 2, -3, -3, -3}, 4},
};

enum class Start { Smooth, Sharp, Loose };
inline const char* name_of(Start s) { return s == Start::Smooth ? "smooth" : s == Start::Sharp ? "sharp" : "loose"; }
inline void PrintTo(Start s, std::ostream* out) { *out << name_of(s); }

// A compact closed-braid diagram 20 mm across (smooth, or with the corners of a hand-drawn
// diagram), or a loose one 32 mm across, with 60 mm straight tails.
inline std::vector<physics::Vec3> start_shape(const KnotCase& knot, Start start) {
  topology::BraidLayout layout;  // unit-free: scaled to metres below
  layout.sharp = start == Start::Sharp;
  const double across = 2 * (layout.inner_radius + (knot.strands - 1) * layout.spacing);
  const double scale = (start == Start::Loose ? 0.032 : 0.020) / across;
  std::vector<physics::Vec3> line = topology::braid_long_knot(knot.word, knot.strands, layout, 0.060 / scale);
  for (auto& p : line) p *= scale;
  return line;
}

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizerBuild = true;
#else
constexpr bool kSanitizerBuild = false;
#endif

inline void report(const std::string& label, const JamOutcome& o) {
  if (std::getenv("LAPKNOT_JAM_REPORT") == nullptr) return;
  std::printf("%-28s %s -> %s | changed frames %d of %d | pass-throughs %d | fault %d | 20 N %d, peak %.1f N | strain %.3f "
              "| min gap %.3f mm | %.2f s simulated, %ld sub-steps, %.2f s wall\n",
              label.c_str(), o.start_type.c_str(), o.end_type.c_str(), o.frames_changed, o.frames, o.pass_throughs, o.fault,
              o.reached_target, o.peak_tension, o.max_strain, 1e3 * o.min_gap, o.simulated, o.substeps, o.wall_seconds);
  std::fflush(stdout);
}

inline void expect_kept(const JamOutcome& o, const std::string& expected) {
  EXPECT_EQ(o.start_type, expected);
  EXPECT_EQ(o.frames_changed, 0) << "first changed at " << o.first_change_time << " s to " << o.first_change_type;
  EXPECT_EQ(o.pass_throughs, 0) << "first at " << o.first_pass_through_time << " s, links " << o.pass_link_a << " and "
                                << o.pass_link_b;
  EXPECT_FALSE(o.fault) << physics::to_string(o.fault_report.status) << " in " << o.fault_report.stage << " at node "
                        << o.fault_report.node << ", t = " << o.fault_time << " s";
  EXPECT_TRUE(o.reached_target) << "peak " << o.peak_tension << " N";
  EXPECT_EQ(o.end_type, expected);
  EXPECT_GT(o.frames, 100);
}

}  // namespace lapknot::knots_testing
