// The crossing tracker per physics step (issue 23.4): at most 5 us at 120 nodes, so that it can
// run every step beside a 40 us physics step while the classifier checks it every 10 ms.
// Threads of 120 nodes, 0.3 m, moving as a hand moves them between two 1 ms steps (the fastest
// node at 0.1 m/s), played forward and back so that the motion never jumps.
#include <benchmark/benchmark.h>

#include "../tests/topology/knot_motion_support.hpp"
#include "../tests/topology/knot_test_support.hpp"
#include "lapknot/topology/knot_tracker.hpp"

namespace {

using namespace lapknot::topology;
using namespace lapknot::topology::testing;

struct Motion {
  std::vector<Thread> states;
  std::vector<std::vector<std::pair<int, int>>> contacts;
};

// Forward then back: state k of a cycle of 2 (n - 1).
const Thread& at(const std::vector<Thread>& states, std::size_t k) {
  const std::size_t period = 2 * (states.size() - 1);
  const std::size_t i = k % period;
  return states[i < states.size() ? i : period - i];
}

// Turns a knot about an axis through its centroid, the fastest node at 0.1 mm per step.
Motion turning_knot(const Thread& knot, bool with_contacts) {
  double radius = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : knot) centre += p;
  centre /= static_cast<double>(knot.size());
  for (const auto& p : knot) radius = std::max(radius, (p - centre).norm());
  const int steps = 1000;
  Motion m;
  m.states = turning(with_noise(knot, 1), Eigen::Vector3d(0.3, 1.0, 0.2), steps * 1e-4 / radius, steps);
  if (with_contacts) {
    // Links within 1 mm of each other, as the physics' contact pairs of a knot pulled snug.
    for (const Thread& s : m.states) m.contacts.push_back(contacts_within(s, 1e-3));
  }
  return m;
}

void run(benchmark::State& state, const Motion& motion) {
  CrossingTrackerOptions options;
  if (const char* reach = std::getenv("LAPKNOT_TRACKER_REACH")) options.reach = std::atof(reach);  // for tuning
  CrossingTracker tracker(options);
  std::size_t k = 0;
  for (auto _ : state) {
    const std::size_t i = k % (2 * (motion.states.size() - 1));
    const std::size_t index = i < motion.states.size() ? i : 2 * (motion.states.size() - 1) - i;
    const auto& contacts = motion.contacts.empty() ? std::vector<std::pair<int, int>>{} : motion.contacts[index];
    const DiagramChange& change = tracker.update(1e-3 * static_cast<double>(k), at(motion.states, k), contacts);
    benchmark::DoNotOptimize(change.appeared);
    ++k;
  }
  const auto& stats = tracker.stats();
  state.counters["evaluations/step"] = static_cast<double>(stats.evaluations) / static_cast<double>(stats.updates);
  state.counters["builds/step"] = static_cast<double>(stats.broad_phase_builds) / static_cast<double>(stats.updates);
  state.counters["crossings"] = static_cast<double>(tracker.crossings().size());
  state.counters["tight"] = tracker.tight_count();
  state.counters["pairs"] = static_cast<double>(stats.watched_pairs);
}

void BM_CrossingTrackerTurningSquare120(benchmark::State& state) {
  static const Motion motion = turning_knot(suture({right_trefoil(), left_trefoil()}), false);
  run(state, motion);
}
BENCHMARK(BM_CrossingTrackerTurningSquare120)->Unit(benchmark::kMicrosecond);

void BM_CrossingTrackerTurningSquareInContact120(benchmark::State& state) {
  static const Motion motion = turning_knot(suture({right_trefoil(), left_trefoil()}), true);
  run(state, motion);
}
BENCHMARK(BM_CrossingTrackerTurningSquareInContact120)->Unit(benchmark::kMicrosecond);

void BM_CrossingTrackerTurningFls120(benchmark::State& state) {
  static const Motion motion = turning_knot(suture({right_double_throw(), left_trefoil(), right_trefoil()}), true);
  run(state, motion);
}
BENCHMARK(BM_CrossingTrackerTurningFls120)->Unit(benchmark::kMicrosecond);

void BM_CrossingTrackerTyingSquare120(benchmark::State& state) {
  // Straight thread to square knot in 1000 steps: strands pass through each other, so the knot
  // changes and the type is evaluated on those steps (its cost is in the mean).
  static const Motion motion = [] {
    const Thread knot = with_noise(suture({right_trefoil(), left_trefoil()}), 2);
    Motion m;
    m.states = morphing(with_noise(straightened(knot), 3), knot, 1000);
    return m;
  }();
  run(state, motion);
}
BENCHMARK(BM_CrossingTrackerTyingSquare120)->Unit(benchmark::kMicrosecond);

}  // namespace
