// The knot-security pull (training/security.hpp; docs/metrics.md, "Knot security") on the knots
// the bundled scripted instrument ties tie in whole sessions on the long-end scene: the expected
// order of the knots under a wound's pull ramped to 15 N, and no slip without a pull. One process
// runs the four ties once (about 35 s of CPU in Release), so slow.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "lapknot/training/security.hpp"
#include "lapknot/training/session.hpp"

using namespace lapknot;

namespace {

const std::string kRoot = LAPKNOT_SOURCE_DIR;

struct Tied {
  training::SessionResult session;
  training::SecurityResult security;
};

// The scripted tie data/trajectories/tie-KNOT-{left,right}.json on the long-end scene, then pulled.
const Tied& tied(const std::string& knot) {
  static std::map<std::string, Tied> cache;
  auto found = cache.find(knot);
  if (found != cache.end()) return found->second;
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/instrument-tie-long.json";
  spec.devices = {"scripted:" + kRoot + "/data/trajectories/tie-" + knot + "-left.json",
                  "scripted:" + kRoot + "/data/trajectories/tie-" + knot + "-right.json"};
  Tied t;
  t.session = training::run_session(spec);
  t.security = training::knot_security(t.session.scene, t.session.final_state);
  const auto& s = t.security;
  std::printf("%-12s %-10s slip %6.2f mm, held %d, untied %d, broke %d, failed at %5.2f N, after: %s, peak link %.1f N, cpu %.2f s\n",
              knot.c_str(), std::string(to_string(t.session.knot.final.type)).c_str(), s.slip * 1e3, s.held, s.untied, s.broke, s.failure_force,
              std::string(to_string(s.type_after)).c_str(), s.peak_tension, s.cpu_seconds);
  return cache.emplace(knot, std::move(t)).first->second;
}

}  // namespace

TEST(KnotSecurityOrder, ScriptedKnotsUnderAWoundsPull) {
  const Tied& single = tied("single-long");
  const Tied& square = tied("square");
  const Tied& granny = tied("granny");
  const Tied& surgeon = tied("surgeon");
  ASSERT_EQ(to_string(single.session.knot.final.type), "overhand");
  ASSERT_EQ(to_string(square.session.knot.final.type), "square");
  ASSERT_EQ(to_string(granny.session.knot.final.type), "granny");
  ASSERT_EQ(to_string(surgeon.session.knot.final.type), "surgeon");
  const double tolerance = training::SecurityPull{}.slip_tolerance;
  for (const Tied* t : {&single, &square, &granny, &surgeon}) {
    EXPECT_TRUE(t->security.bite_found);
    EXPECT_TRUE(t->security.completed);
    EXPECT_FALSE(t->security.broke);
    ASSERT_FALSE(t->security.curve.empty());
    // The re-simulation is short beside the session it follows.
    EXPECT_LT(t->security.cpu_seconds, 0.5 * t->session.stats.wall_seconds + 2.0);
  }
  // A single throw gives way at once: its ears are drawn through (measured: untied, 104 mm).
  EXPECT_TRUE(single.security.untied);
  EXPECT_FALSE(single.security.held);
  EXPECT_LT(single.security.failure_force, 2.0);
  // ...and slips more than the square knot, which stays a knot to the ramp's end (measured 37 mm).
  EXPECT_GT(single.security.slip, square.security.slip + 10 * tolerance);
  EXPECT_FALSE(square.security.untied);
  // A granny slips more than a square knot (measured: it comes apart, 105 mm).
  EXPECT_GT(granny.security.slip, square.security.slip + 10 * tolerance);
  // Not asserted because it does not hold on these knots (docs/metrics.md, "Knot security"): the
  // square and the surgeon's knot holding to the ramp's end. Both slide tens of mm, and the
  // surgeon's knot comes apart near 7 N.
}

TEST(KnotSecurityOrder, WithoutAPullNothingSlips) {
  // The square knot set and let go, then a ramp to 0 N: the loop keeps its thread (the wound may
  // close a little as the set knot settles: slip is then slightly negative).
  const Tied& square = tied("square");
  training::SecurityPull none;
  none.peak_force = 0;
  const auto r = training::knot_security(square.session.scene, square.session.final_state, none);
  EXPECT_TRUE(r.completed);
  EXPECT_TRUE(r.held);
  EXPECT_LT(std::abs(r.slip), none.slip_tolerance);
  EXPECT_FALSE(r.untied);
}
