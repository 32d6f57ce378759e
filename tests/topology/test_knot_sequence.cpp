// Throws as events of the tracked crossing sequence: a throw forms as a strand is pulled through
// (morphs of generator threads), is laid down when the contact pairs hold all its crossings,
// slips when they let go, and a throw never laid down is an air knot; a throw whose strands are
// held against the pad is laid down too; the grasps say which instrument wrapped. The scored
// throws: the tracked ones where the classifier's agree, the classifier's where not.
#include "lapknot/topology/knot_sequence.hpp"

#include <array>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "knot_motion_support.hpp"
#include "knot_test_support.hpp"
#include "lapknot/topology/knot_io.hpp"

namespace lapknot::topology {
namespace {

using namespace testing;

// An unknotted bump: a flat circle tied along the line like a throw.
Thread loop_body() {
  Thread circle;
  for (int k = 0; k < 60; ++k) circle.emplace_back(std::cos(2 * M_PI * k / 60), std::sin(2 * M_PI * k / 60), 0.0);
  return circle;
}

struct Attempt {
  CrossingTracker tracker;
  ThrowSequence sequence;
  double t = 0;
  std::vector<int> grasps;
  std::vector<int> pad;  // nodes against the pad
  void step(const Thread& state, const std::vector<std::pair<int, int>>& contacts = {}) {
    tracker.update(t, state, contacts);
    sequence.observe(tracker, grasps, pad);
    t += 1e-3;
  }
  void hold(const Thread& state, double seconds, bool in_contact) {
    const auto contacts = in_contact ? contacts_within(state, 1e9) : std::vector<std::pair<int, int>>{};
    for (double until = t + seconds; t < until;) step(state, contacts);
  }
  std::vector<std::string> kinds() const {
    std::vector<std::string> out;
    for (const ThrowEvent& e : sequence.events()) out.emplace_back(throw_event_name(e.kind));
    return out;
  }
};

TEST(KnotSequence, FormedLaidDownSlippedAndAnAirKnot) {
  const Thread straight = with_noise(straightened(suture({right_trefoil(), loop_body()})), 11);
  const Thread first = with_noise(suture({right_trefoil(), loop_body()}), 12);
  const Thread both = with_noise(suture({right_trefoil(), left_trefoil()}), 13);
  Attempt run;
  run.grasps = {4, 115};  // the left instrument near node 0, the right near the last node
  for (const Thread& s : morphing(straight, first, 300)) run.step(s);
  run.hold(first, 0.05, false);
  ASSERT_EQ(run.sequence.throws().size(), 1u);
  const TrackedThrow& one = run.sequence.throws()[0];
  EXPECT_EQ(one.wraps, 1);
  EXPECT_EQ(to_string(one.sense), "right");
  EXPECT_EQ(one.crossing_ids.size(), 3u);
  // The first throw is nearer node 0: its short tail is the left instrument's.
  EXPECT_EQ(one.instrument, 0);
  EXPECT_FALSE(one.laid);

  EXPECT_EQ(run.sequence.current_text(), "throw 1 single (right), loose");
  run.hold(first, 0.05, true);
  EXPECT_EQ(run.sequence.current_text(), "throw 1 single (right), laid down");
  EXPECT_TRUE(run.sequence.throws()[0].laid);
  EXPECT_GE(run.sequence.throws()[0].laid_at, 0);
  run.hold(first, 0.05, false);
  EXPECT_FALSE(run.sequence.throws()[0].laid);

  for (const Thread& s : morphing(first, both, 300)) run.step(s);
  run.hold(both, 0.05, false);
  run.sequence.finish(run.tracker);
  ASSERT_EQ(run.sequence.throws().size(), 2u) << ::testing::PrintToString(run.kinds());
  EXPECT_EQ(to_string(run.sequence.throws()[1].sense), "left");
  EXPECT_EQ(run.sequence.throws()[1].instrument, 1);
  EXPECT_EQ(run.sequence.current_text(), "throw 2 single (left), loose");
  EXPECT_EQ(run.kinds(), (std::vector<std::string>{"formed", "laid-down", "slipped", "formed", "air-knot"}));
  // The first throw was laid down once, so forming the second makes no air knot of it.
  const ThrowEvent& air = run.sequence.events().back();
  EXPECT_EQ(air.throw_index, 1);
  EXPECT_EQ(to_string(air.knot_type), "square");
  EXPECT_FALSE(air.gauss.empty());
  EXPECT_TRUE(air.tight_crossings.empty());
  const ThrowEvent& laid = run.sequence.events()[1];
  EXPECT_FALSE(laid.tight_crossings.empty());
}

TEST(KnotSequence, AThrowNeverLaidDownIsAnAirKnotWhenTheNextForms) {
  const Thread first = with_noise(suture({right_trefoil(), loop_body()}), 21);
  const Thread both = with_noise(suture({right_trefoil(), left_trefoil()}), 22);
  Attempt run;
  for (const Thread& s : morphing(with_noise(straightened(first), 23), first, 300)) run.step(s);
  run.hold(first, 0.05, false);
  for (const Thread& s : morphing(first, both, 300)) run.step(s);
  run.hold(both, 0.05, true);
  run.sequence.finish(run.tracker);
  // Both throws are pressed down together at the end: the first still counts as an air knot,
  // since the second formed on top of it while it was loose.
  EXPECT_EQ(run.kinds(), (std::vector<std::string>{"formed", "air-knot", "formed", "laid-down", "laid-down"}));
  EXPECT_EQ(run.sequence.events()[1].throw_index, 0);
  EXPECT_TRUE(run.sequence.throws()[0].laid && run.sequence.throws()[1].laid);
  // No grasps: the wrapping instrument is not known.
  EXPECT_EQ(run.sequence.throws()[0].instrument, -1);
  EXPECT_EQ(run.sequence.current(), &run.sequence.throws()[1]);
}

TEST(KnotSequence, APulledOutThrowIsUndone) {
  const Thread knot = with_noise(suture({left_trefoil()}, 24), 31);
  const Thread line = with_noise(straightened(knot), 32);
  Attempt run;
  for (const Thread& s : morphing(line, knot, 200)) run.step(s);
  run.hold(knot, 0.05, false);
  for (const Thread& s : morphing(knot, line, 200)) run.step(s);
  run.hold(line, 0.05, false);
  EXPECT_EQ(run.kinds(), (std::vector<std::string>{"formed", "undone"}));
  EXPECT_EQ(to_string(run.sequence.throws()[0].sense), "left");
  EXPECT_EQ(run.sequence.current(), nullptr);
  EXPECT_EQ(run.sequence.current_text(), "");
}

// The links of the throw's crossings: {segment_a, segment_b} of each.
std::vector<std::array<int, 2>> crossing_links(const Attempt& run, const TrackedThrow& t) {
  std::vector<std::array<int, 2>> out;
  for (int id : t.crossing_ids) {
    for (const TrackedCrossing& c : run.tracker.crossings()) {
      if (c.id == id) out.push_back({c.segment_a, c.segment_b});
    }
  }
  return out;
}

TEST(KnotSequence, AThrowHeldAgainstThePadIsLaidDownAndOneInTheAirIsAnAirKnot) {
  // No contact pairs at all: the throw's strands never touch each other, as in a simulated
  // single throw drawn down onto the pad. Three runs of the same throw differ only in which nodes
  // touch the pad.
  const Thread first = with_noise(suture({right_trefoil(), loop_body()}), 41);
  const Thread line = with_noise(straightened(first), 42);
  auto formed = [&](Attempt& run) {
    for (const Thread& s : morphing(line, first, 300)) run.step(s);
    run.hold(first, 0.05, false);
    EXPECT_EQ(run.sequence.throws().size(), 1u);
  };
  // 1. One strand of each crossing against the pad (the over or the under one: the link
  //    segment_a): laid down, and slipped when the pad lets go of them.
  Attempt held;
  formed(held);
  ASSERT_EQ(held.sequence.throws().size(), 1u);
  const auto links = crossing_links(held, held.sequence.throws()[0]);
  ASSERT_EQ(links.size(), 3u);
  for (const auto& l : links) held.pad.push_back(l[0]);
  held.hold(first, 0.05, false);
  EXPECT_TRUE(held.sequence.throws()[0].laid);
  EXPECT_EQ(held.sequence.throws()[0].held, 3);
  EXPECT_EQ(held.sequence.throws()[0].tight, 0);
  held.pad.clear();
  held.hold(first, 0.05, false);
  held.sequence.finish(held.tracker);
  EXPECT_EQ(held.kinds(), (std::vector<std::string>{"formed", "laid-down", "slipped"}));
  EXPECT_EQ(held.sequence.throws()[0].slips, 1);

  // 2. Everything but the throw's crossings on the pad (the tails and the far side of the loop,
  //    3 links or more from every crossing link): the throw itself is in the air.
  Attempt air;
  formed(air);
  for (int node = 0; node < static_cast<int>(first.size()); ++node) {
    bool far = true;
    for (const auto& l : links) {
      for (int link : l) far = far && (node < link - 2 || node > link + 3);
    }
    if (far) air.pad.push_back(node);
  }
  ASSERT_GT(air.pad.size(), first.size() / 2);
  air.hold(first, 0.05, false);
  air.sequence.finish(air.tracker);
  EXPECT_EQ(air.kinds(), (std::vector<std::string>{"formed", "air-knot"}));
  EXPECT_EQ(air.sequence.throws()[0].held, 0);

  // 3. Only two of the three crossings against the pad: not laid down.
  Attempt part;
  formed(part);
  part.pad = {links[0][0], links[1][0]};
  part.hold(first, 0.05, false);
  EXPECT_FALSE(part.sequence.throws()[0].laid);
  EXPECT_EQ(part.sequence.throws()[0].held, 2);
}

Throw reference_throw(double time, const std::string& factor) {
  Throw t;
  t.time = time;
  t.wraps = throw_wraps(factor);
  t.sense = factor.ends_with('*') ? ThrowSense::kLeft : ThrowSense::kRight;
  t.factor = factor;
  return t;
}

TrackedThrow tracked_throw(double formed_at, const std::string& factor, int instrument, double laid_at, int slips = 0) {
  TrackedThrow t;
  t.formed_at = formed_at;
  t.factor = factor;
  t.wraps = throw_wraps(factor);
  t.sense = factor.ends_with('*') ? ThrowSense::kLeft : ThrowSense::kRight;
  t.instrument = instrument;
  t.laid_at = laid_at;
  t.slips = slips;
  return t;
}

TEST(ScoredThrows, AreTheTrackedOnesWithTheClassifiersTimesWhereBothAgree) {
  const std::vector<Throw> reference = {reference_throw(4.02, "5_2"), reference_throw(9.5, "3_1*")};
  std::vector<TrackedThrow> tracked = {tracked_throw(3.1, "3_1", 1, -1), tracked_throw(4.0, "5_2", 0, 5.2, 1),
                                       tracked_throw(9.49, "3_1*", 1, -1)};
  tracked[0].undone = true;  // a throw pulled out again before the double was wrapped
  std::string disagreement = "stale";
  const std::vector<Throw> scored = scored_throws(reference, tracked, &disagreement);
  EXPECT_EQ(disagreement, "");
  ASSERT_EQ(scored.size(), 2u);
  EXPECT_TRUE(scored[0].tracked && scored[1].tracked);
  EXPECT_DOUBLE_EQ(scored[0].time, 4.02);  // the classifier's: the task time is unchanged
  EXPECT_DOUBLE_EQ(scored[0].formed_at, 4.0);
  EXPECT_EQ(scored[0].wraps, 2);
  EXPECT_EQ(scored[0].instrument, 0);
  EXPECT_FALSE(scored[0].air_knot);
  EXPECT_DOUBLE_EQ(scored[0].laid_at, 5.2);
  EXPECT_EQ(scored[0].slips, 1);
  EXPECT_EQ(to_string(scored[1].sense), "left");
  EXPECT_TRUE(scored[1].air_knot);
  EXPECT_EQ(scored[1].instrument, 1);
}

TEST(ScoredThrows, AreTheClassifiersWhenTheKnotTypesDisagree) {
  const std::vector<Throw> reference = {reference_throw(4.0, "3_1"), reference_throw(9.5, "3_1*")};
  // The tracker saw the second throw with the first's sense (a granny, not a square).
  const std::vector<TrackedThrow> tracked = {tracked_throw(3.99, "3_1", 0, 5.0), tracked_throw(9.48, "3_1", 1, -1)};
  std::string disagreement;
  const std::vector<Throw> scored = scored_throws(reference, tracked, &disagreement);
  EXPECT_EQ(disagreement, "the tracker's throws 3_1,3_1, the classifier's 3_1,3_1*: the classifier's are scored");
  ASSERT_EQ(scored.size(), 2u);
  EXPECT_EQ(to_string(scored[1].sense), "left");
  // The first matched and keeps the tracker's state; the second did not and has none.
  EXPECT_TRUE(scored[0].tracked);
  EXPECT_DOUBLE_EQ(scored[0].laid_at, 5.0);
  EXPECT_FALSE(scored[1].tracked);
  EXPECT_FALSE(scored[1].air_knot);
  // A tracker that followed nothing (a thread torn at once): the classifier's list, untracked.
  const std::vector<Throw> alone = scored_throws(reference, {}, &disagreement);
  EXPECT_EQ(alone.size(), 2u);
  EXPECT_FALSE(alone[0].tracked);
  EXPECT_EQ(disagreement, "the tracker's throws none, the classifier's 3_1,3_1*: the classifier's are scored");
}

TEST(ScoredThrows, AreStoredWithTheTrackersState) {
  // What an attempt keeps in its throw_sequence_json (and the web attempt view shows).
  const std::vector<Throw> reference = {reference_throw(4.0, "3_1"), reference_throw(9.5, "3_1*")};
  const std::vector<TrackedThrow> tracked = {tracked_throw(3.99, "3_1", 0, 5.0, 2), tracked_throw(9.48, "3_1*", 2, -1)};
  std::vector<Throw> scored = scored_throws(reference, tracked);
  scored.push_back(reference_throw(12.0, "3_1"));  // one the tracker did not follow
  const nlohmann::json stored = nlohmann::json::parse(throws_json(scored));
  ASSERT_EQ(stored.size(), 3u);
  EXPECT_EQ(stored[0]["factor"], "3_1");
  EXPECT_EQ(stored[0]["tracked"], true);
  EXPECT_EQ(stored[0]["formed_at"], 3.99);
  EXPECT_EQ(stored[0]["hand"], "left");
  EXPECT_EQ(stored[0]["laid_down"], true);
  EXPECT_EQ(stored[0]["laid_at"], 5.0);
  EXPECT_EQ(stored[0]["air_knot"], false);
  EXPECT_EQ(stored[0]["slips"], 2);
  EXPECT_EQ(stored[1]["hand"], "unknown");  // instrument 2: no such hand
  EXPECT_EQ(stored[1]["air_knot"], true);
  EXPECT_TRUE(stored[1]["laid_at"].is_null());
  EXPECT_EQ(stored[2]["tracked"], false);
  EXPECT_FALSE(stored[2].contains("hand"));
  EXPECT_EQ(stored[2]["time"], 12.0);
}

}  // namespace
}  // namespace lapknot::topology
