// The crossing tracker on the bundled physics cases (simulated here as `lapknot simulate` runs
// them: a trefoil pulled into its jam, an overhand tightened): the tracker every step with the
// simulator's contact pairs, the classifier (the reference) every 10 steps as a session checks it.
// The knot types agree, and the contact pairs show the throw being laid down as it is pulled.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "lapknot/topology/knot_sequence.hpp"
#include "lapknot/engine/scene.hpp"
#include "lapknot/physics/simulator.hpp"

namespace lapknot::topology {
namespace {

// Whole simulations: about 1 s in Release, 35 s under ASan+UBSan (CI's budget), where the
// tracker's own tests (test_knot_tracker.cpp) cover its code.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizerBuild = true;
#else
constexpr bool kSanitizerBuild = false;
#endif

struct CaseRun {
  int steps = 0, checked = 0, agreed = 0;
  int tight_first = -1, tight_last = -1, crossings_last = 0;
  std::string type_first, type_last;
  CrossingTrackerStats stats;
  std::vector<std::string> events;
};

CaseRun run_case(const std::string& relative_path) {
  const engine::Scene scene = engine::load_scene(std::string(LAPKNOT_SOURCE_DIR) + "/" + relative_path);
  physics::Simulator sim(scene.model, scene.options);
  physics::ThreadState state = scene.initial;
  std::vector<physics::ControlNode> controls;
  CrossingTracker tracker;
  ThrowSequence sequence;
  std::vector<std::pair<int, int>> pairs;
  CaseRun out;
  const long steps = std::lround(scene.duration / scene.dt);
  for (long k = 1; k <= steps; ++k) {
    engine::controls_at(scene, scene.initial, k * scene.dt, controls);
    const auto report = sim.step(state, controls, scene.dt);
    if (report.status != physics::StepStatus::Ok) break;
    pairs.clear();
    for (const auto& c : sim.contacts()) pairs.emplace_back(c.link_a, c.link_b);
    tracker.update(state.time, state.position, pairs);
    sequence.observe(tracker);
    ++out.steps;
    if (out.tight_first < 0) out.tight_first = tracker.tight_count(), out.type_first = to_string(tracker.knot().type);
    if (k % 10 == 0) {
      const std::string reference(to_string(classify_knot(state.position, pairs).type));
      if (reference != "too-complex" && to_string(tracker.knot().type) != "too-complex") {
        ++out.checked;
        out.agreed += reference == to_string(tracker.knot().type);
      }
    }
  }
  sequence.finish(tracker);
  out.tight_last = tracker.tight_count();
  out.crossings_last = static_cast<int>(tracker.crossings().size());
  out.type_last = to_string(tracker.knot().type);
  out.stats = tracker.stats();
  for (const ThrowEvent& e : sequence.events()) out.events.emplace_back(throw_event_name(e.kind));
  std::printf("%s: %d steps, %d/%d checks agree, %ld evaluations, %ld builds, tight %d -> %d of %d, events:",
              relative_path.c_str(), out.steps, out.agreed, out.checked, out.stats.evaluations, out.stats.broad_phase_builds,
              out.tight_first, out.tight_last, out.crossings_last);
  for (const auto& e : out.events) std::printf(" %s", e.c_str());
  std::printf("\n");
  return out;
}

TEST(KnotTrackerPhysics, TrefoilPulledIntoItsJam) {
  if (kSanitizerBuild) GTEST_SKIP() << "a whole simulation: run in the Release build";
  const CaseRun r = run_case("data/cases/trefoil-pulled-into-its-jam.json");
  ASSERT_GT(r.checked, 50);
  EXPECT_GE(r.agreed, 0.99 * r.checked);
  EXPECT_EQ(r.type_first, "overhand");
  EXPECT_EQ(r.type_last, "overhand");
  // Loose at the start (one crossing touching), all its crossings in contact at the jam: the
  // pairs say it was laid down.
  EXPECT_LT(r.tight_first, r.tight_last);
  EXPECT_EQ(r.tight_last, r.crossings_last);
  EXPECT_GE(r.tight_last, 3);
  EXPECT_NE(std::find(r.events.begin(), r.events.end(), "laid-down"), r.events.end());
  EXPECT_EQ(std::find(r.events.begin(), r.events.end(), "air-knot"), r.events.end());
}

TEST(KnotTrackerPhysics, OverhandTightened) {
  if (kSanitizerBuild) GTEST_SKIP() << "a whole simulation: run in the Release build";
  const CaseRun r = run_case("data/scenes/overhand-tighten.json");
  ASSERT_GT(r.checked, 30);
  EXPECT_GE(r.agreed, 0.99 * r.checked);
  EXPECT_EQ(r.type_last, "overhand");
  EXPECT_LT(r.stats.evaluations, r.steps / 10);
  EXPECT_EQ(r.tight_first, 0);
  EXPECT_EQ(r.tight_last, r.crossings_last);
}

}  // namespace
}  // namespace lapknot::topology
