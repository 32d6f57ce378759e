#include "lapknot/curriculum/proficiency.hpp"

#include <gtest/gtest.h>

namespace lapknot::curriculum {
namespace {

std::vector<bool> passes(int n) { return std::vector<bool>(static_cast<std::size_t>(n), true); }

std::vector<bool> concat(std::vector<bool> a, const std::vector<bool>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

const ProficiencyRule kFls{2, 10};

TEST(Proficiency, OneInARowIsNotYetTheRun) {
  const ProficiencyProgress p = evaluate_proficiency(kFls, 80, passes(1));
  EXPECT_FALSE(p.proficient);
  EXPECT_FALSE(p.run_complete);
  EXPECT_EQ(p.current_run, 1);
  EXPECT_EQ(p.passes_still_needed, 11);
  EXPECT_EQ(p.remaining_practice, 79);
}

TEST(Proficiency, TwoInARowThenNineMoreIsNotEnough) {
  const ProficiencyProgress p = evaluate_proficiency(kFls, 80, passes(11));
  EXPECT_FALSE(p.proficient);
  EXPECT_TRUE(p.run_complete);
  EXPECT_EQ(p.additional_passes, 9);
  EXPECT_EQ(p.passes_still_needed, 1);
}

TEST(Proficiency, TwoInARowThenTenMoreIsProficientAtTwelve) {
  const ProficiencyProgress p = evaluate_proficiency(kFls, 80, passes(12));
  EXPECT_TRUE(p.proficient);
  EXPECT_EQ(p.attempts_to_proficiency, 12);
  EXPECT_EQ(p.passes_still_needed, 0);
  EXPECT_EQ(p.remaining_practice, 68);
}

TEST(Proficiency, AFailBreaksTheRunButNotTheAdditionalCount) {
  // P F P P: the first pass is lost to the fail, the run completes at attempt 4.
  const std::vector<bool> broken = {true, false, true, true};
  const ProficiencyProgress run = evaluate_proficiency(kFls, 80, broken);
  EXPECT_TRUE(run.run_complete);
  EXPECT_EQ(run.additional_passes, 0);
  // After the run, fails only delay: 5 passes, a fail, 5 passes -> proficient at 4 + 11 = 15.
  const auto history = concat(concat(concat(broken, passes(5)), {false}), passes(5));
  const ProficiencyProgress p = evaluate_proficiency(kFls, 80, history);
  EXPECT_TRUE(p.proficient);
  EXPECT_EQ(p.attempts_to_proficiency, 15);
  // P F P F ...: never two in a row.
  std::vector<bool> alternating;
  for (int i = 0; i < 40; ++i) alternating.push_back(i % 2 == 0);
  const ProficiencyProgress never = evaluate_proficiency(kFls, 80, alternating);
  EXPECT_FALSE(never.run_complete);
  EXPECT_EQ(never.current_run, 0);  // ends on a fail
  EXPECT_EQ(never.passes_still_needed, 12);
}

TEST(Proficiency, ProficiencyIsPermanent) {
  const auto history = concat(passes(12), std::vector<bool>(5, false));
  const ProficiencyProgress p = evaluate_proficiency(kFls, 80, history);
  EXPECT_TRUE(p.proficient);
  EXPECT_EQ(p.attempts_to_proficiency, 12);
  EXPECT_EQ(p.attempts_counted, 17);
}

TEST(Proficiency, PracticeCapStopsCounting) {
  // 78 fails then 12 passes: only attempts 79 and 80 count, so the run completes but no more.
  const auto history = concat(std::vector<bool>(78, false), passes(12));
  const ProficiencyProgress p = evaluate_proficiency(kFls, 80, history);
  EXPECT_FALSE(p.proficient);
  EXPECT_TRUE(p.run_complete);
  EXPECT_EQ(p.attempts_counted, 80);
  EXPECT_TRUE(p.practice_cap_reached);
  EXPECT_EQ(p.remaining_practice, 0);
  EXPECT_FALSE(p.still_reachable);
  // One attempt before the cap: still open, and 12 passes can no longer fit in 1 attempt.
  const ProficiencyProgress before = evaluate_proficiency(kFls, 80, std::vector<bool>(79, false));
  EXPECT_FALSE(before.practice_cap_reached);
  EXPECT_EQ(before.remaining_practice, 1);
  EXPECT_FALSE(before.still_reachable);
  // Proficient exactly on the last allowed attempt.
  const ProficiencyProgress last = evaluate_proficiency(kFls, 80, concat(std::vector<bool>(68, false), passes(12)));
  EXPECT_TRUE(last.proficient);
  EXPECT_EQ(last.attempts_to_proficiency, 80);
  EXPECT_TRUE(last.practice_cap_reached);
}

TEST(Proficiency, ZeroAdditionalMeansTheRunAlone) {
  const ProficiencyProgress p = evaluate_proficiency({3, 0}, 10, {false, true, true, true});
  EXPECT_TRUE(p.proficient);
  EXPECT_EQ(p.attempts_to_proficiency, 4);
  EXPECT_FALSE(evaluate_proficiency({3, 0}, 10, {true, true, false, true, true}).proficient);
}

TEST(Proficiency, NoHistory) {
  const ProficiencyProgress p = evaluate_proficiency(kFls, 80, {});
  EXPECT_FALSE(p.proficient);
  EXPECT_EQ(p.remaining_practice, 80);
  EXPECT_EQ(p.passes_still_needed, 12);
  EXPECT_TRUE(p.still_reachable);
}

Curriculum three_exercises() {
  // a -> b (default chain), c needs a and b explicitly.
  Curriculum c;
  for (const char* id : {"a", "b", "c"}) {
    Exercise e;
    e.id = id;
    e.proficiency = {1, 1};
    e.practice_cap = 5;
    c.exercises.push_back(e);
  }
  c.exercises[1].prerequisites = {"a"};
  c.exercises[2].prerequisites = {"a", "b"};
  return c;
}

TEST(Unlocking, FollowsPrerequisites) {
  const Curriculum c = three_exercises();
  auto states = evaluate_curriculum(c, {});
  EXPECT_EQ(states[0].status, ExerciseStatus::open);
  EXPECT_EQ(states[1].status, ExerciseStatus::locked);
  EXPECT_EQ(states[2].status, ExerciseStatus::locked);
  EXPECT_EQ(states[2].missing_prerequisites, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(next_open_exercise(states)->exercise_id, "a");

  const auto after_a = evaluate_curriculum(c, {{"a", {true, true}}});
  EXPECT_EQ(after_a[0].status, ExerciseStatus::proficient);
  EXPECT_EQ(after_a[1].status, ExerciseStatus::open);
  EXPECT_EQ(after_a[2].status, ExerciseStatus::locked);
  EXPECT_EQ(after_a[2].missing_prerequisites, (std::vector<std::string>{"b"}));
  EXPECT_EQ(newly_unlocked(states, after_a), (std::vector<std::string>{"b"}));
  EXPECT_EQ(next_open_exercise(after_a)->exercise_id, "b");

  const auto all = evaluate_curriculum(c, {{"a", {true, true}}, {"b", {false, true, true}}});
  EXPECT_EQ(all[2].status, ExerciseStatus::open);
  EXPECT_EQ(newly_unlocked(after_a, all), (std::vector<std::string>{"c"}));
}

TEST(Unlocking, CappedExerciseIsNotOfferedAgain) {
  const Curriculum c = three_exercises();
  const auto states = evaluate_curriculum(c, {{"a", std::vector<bool>(5, false)}});
  EXPECT_EQ(states[0].status, ExerciseStatus::open);
  EXPECT_TRUE(states[0].progress.practice_cap_reached);
  EXPECT_EQ(next_open_exercise(states), nullptr);
  EXPECT_EQ(states[1].status, ExerciseStatus::locked);
}

TEST(Status, Names) {
  EXPECT_STREQ(to_string(ExerciseStatus::locked), "locked");
  EXPECT_STREQ(to_string(ExerciseStatus::open), "open");
  EXPECT_STREQ(to_string(ExerciseStatus::proficient), "proficient");
}

// Guidance fading (issue 31).
GuidancePlan three_stages() {
  GuidancePlan plan;
  plan.stages = {{1.0, 2, {}}, {0.5, 1, {}}, {0.0, 0, {}}};
  return plan;
}

TEST(GuidanceFading, ATraineeMovesOnAfterTheStagesPassesAtItsLevel) {
  const GuidancePlan plan = three_stages();
  std::vector<GuidedAttempt> history;
  GuidanceProgress at = guidance_progress(plan, history);
  EXPECT_EQ(at.stage, 0u);
  EXPECT_EQ(at.level, 1.0);
  EXPECT_EQ(at.passes_to_next, 2);
  history.push_back({1.0, true});
  history.push_back({1.0, false});  // a fail at full guidance: still one pass to go
  at = guidance_progress(plan, history);
  EXPECT_EQ(at.stage, 0u);
  EXPECT_EQ(at.passes_at_stage, 1);
  EXPECT_EQ(at.passes_to_next, 1);
  history.push_back({1.0, true});
  at = guidance_progress(plan, history);
  EXPECT_EQ(at.stage, 1u);
  EXPECT_EQ(at.level, 0.5);
  EXPECT_EQ(at.passes_to_next, 1);
  history.push_back({0.0, true});  // an instructor's "off": leaves the stage as it is
  history.push_back({1.0, true});  // and "full"
  EXPECT_EQ(guidance_progress(plan, history).stage, 1u);
  history.push_back({0.5, true});
  at = guidance_progress(plan, history);
  EXPECT_EQ(at.stage, 2u);
  EXPECT_EQ(at.level, 0.0);
  EXPECT_EQ(at.passes_to_next, 0);
  history.push_back({0.0, false});
  history.push_back({0.0, true});
  EXPECT_EQ(guidance_progress(plan, history).stage, 2u);  // the last stage is for good
}

}  // namespace
}  // namespace lapknot::curriculum
