// The crossing tracker on moving threads: its diagram is the projection's at every step, the knot
// type it carries agrees with the full classifier, Reidemeister moves keep the type without an
// evaluation, a strand passed through another re-evaluates it, and the contact pairs tell tight
// crossings from loose ones.
#include "lapknot/topology/knot_tracker.hpp"

#include <gtest/gtest.h>

#include <memory>

#include "knot_motion_support.hpp"
#include "knot_test_support.hpp"
#include "lapknot/topology/knot_projection.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::topology {
namespace {

using namespace testing;

// Crossings renumbered by first appearance along the curve, as the tracker numbers them.
GaussCode in_order_of_appearance(const GaussCode& code) {
  GaussCode out;
  std::vector<int> number(code.signs.size(), -1);
  for (const GaussEvent& e : code.events) {
    int& n = number[static_cast<std::size_t>(e.crossing)];
    if (n < 0) {
      n = static_cast<int>(out.signs.size());
      out.signs.push_back(code.signs[static_cast<std::size_t>(e.crossing)]);
    }
    out.events.push_back({n, e.over});
  }
  return out;
}

bool same_code(const GaussCode& a, const GaussCode& b) {
  if (a.signs != b.signs || a.events.size() != b.events.size()) return false;
  for (std::size_t k = 0; k < a.events.size(); ++k) {
    if (a.events[k].crossing != b.events[k].crossing || a.events[k].over != b.events[k].over) return false;
  }
  return true;
}

struct Agreement {
  int steps = 0, same_diagram = 0, both_typed = 0, same_type = 0;
  CrossingTrackerStats stats;
  std::vector<std::string> types;  // the tracker's, per step
};

// Runs the tracker over the states; the classifier (the reference) every `check_every` states.
Agreement follow(const std::vector<Thread>& states, int check_every = 1) {
  CrossingTracker tracker;
  Agreement a;
  double t = 0;
  for (std::size_t k = 0; k < states.size(); ++k, t += 1e-3) {
    tracker.update(t, states[k]);
    ++a.steps;
    const ThreadProjection reference = project_thread(states[k], {}, tracker.direction());
    if (same_code(in_order_of_appearance(reference.code), tracker.gauss_code())) ++a.same_diagram;
    a.types.emplace_back(to_string(tracker.knot().type));
    if (k % static_cast<std::size_t>(check_every) != 0) continue;
    const std::string classified(to_string(classify_knot(states[k]).type));
    if (classified == "too-complex" || to_string(tracker.knot().type) == "too-complex") continue;
    ++a.both_typed;
    if (classified == to_string(tracker.knot().type)) ++a.same_type;
  }
  a.stats = tracker.stats();
  return a;
}

TEST(KnotTracker, DiagramIsTheProjectionEveryStepAndTypesAgree) {
  // Turning knots (every Reidemeister move in the picture) and morphs through the thread itself
  // (knots made and unmade), each step a fraction of a link.
  // Noise keeps links of the straight tails off one line (collinear links make the exact crossing
  // test a coin toss, for the reference as for the tracker).
  const Thread square = with_noise(suture({right_trefoil(), left_trefoil()}), 1);
  const Thread surgeon = with_noise(suture({right_double_throw(), left_trefoil()}), 2);
  const Thread granny = with_noise(suture({left_trefoil(), left_trefoil()}, 14), 3);
  std::vector<std::vector<Thread>> runs = {
      turning(square, Eigen::Vector3d(0.3, 1.0, 0.2), 2.0, 600),
      turning(surgeon, Eigen::Vector3d(1.0, -0.4, 0.5), 1.5, 500),
      morphing(with_noise(straightened(granny), 4), granny, 400),
      morphing(square, surgeon, 400),
  };
  int steps = 0, same_diagram = 0, both = 0, same = 0;
  long evaluations = 0;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const Agreement a = follow(runs[r]);
    steps += a.steps, same_diagram += a.same_diagram, both += a.both_typed, same += a.same_type;
    evaluations += a.stats.evaluations;
    EXPECT_EQ(a.same_diagram, a.steps) << "run " << r;
  }
  ASSERT_GT(both, 1500);
  EXPECT_GE(same, 0.99 * both) << same << " of " << both << " states";
  // The type was evaluated on a small part of the steps: the rest were explained as moves.
  EXPECT_LT(evaluations, steps / 4) << evaluations << " evaluations in " << steps << " steps";
  std::printf("tracker vs classifier: %d of %d states agree; %d steps, %ld evaluations\n", same, both, steps, evaluations);
}

TEST(KnotTracker, ReidemeisterMovesKeepTheTypeWithoutEvaluating) {
  const Thread trefoil = with_noise(suture({right_trefoil()}, 24), 5);
  CrossingTracker tracker;
  DiagramChange seen;
  const auto states = turning(trefoil, Eigen::Vector3d(0.2, 1.0, 0.1), 3.0, 900);
  for (std::size_t k = 0; k < states.size(); ++k) {
    const DiagramChange& c = tracker.update(1e-3 * static_cast<double>(k), states[k]);
    seen.reidemeister_1 += c.reidemeister_1;
    seen.reidemeister_2 += c.reidemeister_2;
    seen.reordered = seen.reordered || c.reordered;
    seen.slid += c.slid;
    EXPECT_EQ(to_string(tracker.knot().type), "overhand") << "step " << k;
  }
  EXPECT_GT(seen.reidemeister_2, 0);
  EXPECT_GT(seen.slid, 0);
  EXPECT_EQ(tracker.stats().flips, 0);
  EXPECT_LT(tracker.stats().evaluations, 0.05 * static_cast<double>(states.size()));
  // Fewer broad-phase builds than steps: the padded discs hold for several steps.
  EXPECT_LT(tracker.stats().broad_phase_builds, static_cast<long>(states.size()));
}

TEST(KnotTracker, AStrandThroughTheThreadFlipsACrossingAndReEvaluates) {
  const Thread knot = with_noise(suture({right_trefoil()}, 24), 6);
  CrossingTracker tracker;
  const auto states = morphing(with_noise(straightened(knot), 7), knot, 300);
  int changes = 0;
  for (std::size_t k = 0; k < states.size(); ++k) {
    const DiagramChange& c = tracker.update(1e-3 * static_cast<double>(k), states[k]);
    if (k == 0) {
      EXPECT_EQ(to_string(tracker.knot().type), "unknot");
    }
    if (c.type_changed && k > 0) {
      ++changes;
      EXPECT_TRUE(c.flipped > 0 || c.unexplained);
    }
  }
  EXPECT_EQ(to_string(tracker.knot().type), "overhand");
  EXPECT_GE(changes, 1);
  EXPECT_GT(tracker.stats().flips, 0);
}

TEST(KnotTracker, ContactPairsTellTightCrossingsFromLooseOnes) {
  // What the physics' pairs add: the same picture, its crossings tight where the links touch.
  // The knot type (topology) is the same with or without them, for the tracker as for the
  // classifier; only the tightness differs.
  const Thread square = with_noise(suture({right_trefoil(), left_trefoil()}), 8);
  CrossingTracker loose;
  loose.update(0, square);
  // Pairs closer than the median distance between the links of a crossing: about half the
  // crossings are in contact.
  std::vector<double> gaps;
  for (const TrackedCrossing& c : loose.crossings()) {
    if (c.segment_b >= loose.link_count()) continue;
    const auto a = static_cast<std::size_t>(c.segment_a), b = static_cast<std::size_t>(c.segment_b);
    gaps.push_back(segment_distance(square[a], square[a + 1], square[b], square[b + 1]));
  }
  ASSERT_GE(gaps.size(), 6u);
  std::nth_element(gaps.begin(), gaps.begin() + static_cast<long>(gaps.size() / 2), gaps.end());
  const auto some = contacts_within(square, gaps[gaps.size() / 2]);
  const auto all_touching = contacts_within(square, 1e9);
  CrossingTrackerOptions exact;
  exact.contact_slack = 0;  // the crossing's own two links must be in the list
  CrossingTracker partly(exact), tight(exact);
  partly.update(0, square, some);
  tight.update(0, square, all_touching);
  EXPECT_EQ(loose.tight_count(), 0);
  EXPECT_GT(partly.tight_count(), 0);
  EXPECT_LT(partly.tight_count(), tight.tight_count());
  int thread_crossings = 0;
  for (const TrackedCrossing& c : tight.crossings()) thread_crossings += c.segment_b < tight.link_count();
  EXPECT_EQ(tight.tight_count(), thread_crossings);
  // A crossing of `partly` is tight exactly when its two links are in the pair list.
  for (const TrackedCrossing& c : partly.crossings()) {
    const bool listed = std::find(some.begin(), some.end(), std::pair{c.segment_a, c.segment_b}) != some.end();
    EXPECT_EQ(c.tight, listed) << c.segment_a << "-" << c.segment_b;
  }
  EXPECT_EQ(loose.gauss_text(), tight.gauss_text());
  EXPECT_EQ(to_string(loose.knot().type), "square");
  EXPECT_EQ(to_string(tight.knot().type), "square");
  EXPECT_EQ(classify_knot(square, some).type, classify_knot(square).type);
}

TEST(KnotTracker, GaussTextNamesEveryPass) {
  CrossingTracker tracker;
  tracker.update(0, suture({right_trefoil()}, 24));
  const std::string text = tracker.gauss_text();
  const int passes = static_cast<int>(std::count(text.begin(), text.end(), ' ')) + 1;
  EXPECT_EQ(passes, 2 * static_cast<int>(tracker.crossings().size()));
  EXPECT_EQ(std::count(text.begin(), text.end(), 'O'), std::count(text.begin(), text.end(), 'U'));
  // Right-handed throw: the reduced diagram's crossings are positive.
  EXPECT_GT(tracker.knot().writhe, 0);
}

TEST(KnotTracker, BadInputIsNamed) {
  CrossingTracker tracker;
  Thread thread = suture({right_trefoil()});
  thread[7].y() = std::nan("");
  try {
    tracker.update(0, thread);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("points[7]"), std::string::npos) << e.what();
  }
  thread[7] = thread[6];
  EXPECT_THROW(tracker.update(0, thread), InputError);
  EXPECT_THROW(tracker.update(0, Thread{Eigen::Vector3d::Zero()}), InputError);
}

}  // namespace
}  // namespace lapknot::topology

long allocation_count();  // tests/physics/alloc_counter.cpp, linked into this executable

namespace lapknot::topology {
namespace {

TEST(KnotTracker, AStepAllocatesNothingAfterWarmUpUnlessItEvaluates) {
  // The haptic rule (docs/style.md): after a first pass over the motion has sized every buffer,
  // a step allocates only when it evaluates the knot type (the Jones polynomial's maps).
  using namespace testing;
  const auto states = turning(with_noise(suture({right_trefoil(), left_trefoil()}), 51), Eigen::Vector3d(0.3, 1.0, 0.2), 0.5, 300);
  const auto contacts = contacts_within(states.front(), 2e-3);
  CrossingTracker tracker;
  double t = 0;
  for (const auto& s : states) tracker.update(t += 1e-3, s, contacts);
  int quiet_steps = 0;
  for (auto it = states.rbegin(); it != states.rend(); ++it) {
    const long before = allocation_count();
    const DiagramChange& change = tracker.update(t += 1e-3, *it, contacts);
    const long allocated = allocation_count() - before;
    if (change.evaluated) continue;
    ++quiet_steps;
    EXPECT_EQ(allocated, 0) << "step " << (it - states.rbegin());
  }
  EXPECT_GT(quiet_steps, 250);
  const long before = allocation_count();
  const auto probe = std::make_unique<int>(1);  // the counter counts
  EXPECT_GT(allocation_count(), before);
}

}  // namespace
}  // namespace lapknot::topology
