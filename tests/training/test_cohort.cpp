// The synthetic cohort (issue 21.5): blended skill profiles, the learning-curve model, the
// options that name exercises, and one short cohort trained into a database end to end.
#include "lapknot/training/cohort.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <set>
#include <unistd.h>

#include "input_error_of.hpp"
#include "lapknot/common/error.hpp"

using namespace lapknot;

namespace {
const std::string kRoot = LAPKNOT_SOURCE_DIR;

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizerBuild = true;
#else
constexpr bool kSanitizerBuild = false;
#endif

// Every numeric field of a profile, in one order.
std::vector<double> numeric_fields(const training::SkillProfile& s) {
  return {s.tempo,           s.tempo_jitter,     s.tremor_m,  s.tremor_hz_min, s.tremor_hz_max, s.wander_m,
          s.aim_m,           s.hesitation_rate,  s.hesitation_s, s.target_tension_N, s.overshoot, s.missed_grasp,
          s.dropped_tail,    s.wrong_sense,      s.air_knot,  s.tear,          s.give_up_s};
}

// A profile whose every field differs from the expert's (give_up_s included), so a field the
// blend forgot shows.
training::SkillProfile every_field_set() {
  training::SkillProfile s = training::skill_profile("novice");
  s.name = "odd";
  s.tremor_hz_min = 4, s.tremor_hz_max = 20;
  s.give_up_s = 90;
  return s;
}

const curriculum::Curriculum& ties() {
  static const curriculum::Curriculum c = curriculum::load_curriculum(kRoot + "/data/curricula/instrument-ties.json");
  return c;
}

training::SyntheticTrainee learner(double rate, double plateau, std::uint64_t seed) {
  training::SyntheticTrainee t;
  t.name = "learner";
  t.start = training::skill_profile("novice");
  t.goal = training::skill_profile("expert");
  t.learning_rate = rate;
  t.plateau = plateau;
  t.seed = seed;
  return t;
}
}  // namespace

TEST(BlendProfiles, EndpointsAreTheProfiles) {
  const auto from = every_field_set();
  const auto to = training::skill_profile("expert");
  const auto at0 = training::blend_profiles(from, to, 0.0);
  const auto at1 = training::blend_profiles(from, to, 1.0);
  EXPECT_EQ(numeric_fields(at0), numeric_fields(from));
  EXPECT_EQ(at0.name, "odd");
  // give_up_s: the expert never gives up (0); at f = 1 that is what the blend says.
  EXPECT_EQ(numeric_fields(at1), numeric_fields(to));
  EXPECT_EQ(at1.name, "expert");
  // Every field really differs between the two ends, so the equalities above test every field.
  const auto a = numeric_fields(from), b = numeric_fields(to);
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_NE(a[k], b[k]) << "field " << k;
}

TEST(BlendProfiles, EveryFieldMovesMonotonicallyAndTheNameSaysWhere) {
  const auto from = training::skill_profile("novice");
  const auto to = training::skill_profile("expert");
  const auto a = numeric_fields(from), b = numeric_fields(to);
  std::vector<double> previous = a;
  for (int step = 1; step <= 20; ++step) {
    const double f = step / 20.0;
    const auto now = numeric_fields(training::blend_profiles(from, to, f));
    for (std::size_t k = 0; k < a.size(); ++k) {
      if (b[k] >= a[k]) {
        EXPECT_GE(now[k], previous[k]) << "field " << k << " at " << f;
      } else {
        EXPECT_LE(now[k], previous[k]) << "field " << k << " at " << f;
      }
      EXPECT_GE(now[k], std::min(a[k], b[k]));
      EXPECT_LE(now[k], std::max(a[k], b[k]));
    }
    previous = now;
  }
  const auto mid = training::blend_profiles(from, to, 0.4);
  EXPECT_EQ(mid.name, "novice->expert 0.40");
  EXPECT_DOUBLE_EQ(mid.tempo, 1.6 + 0.4 * (1.0 - 1.6));
  EXPECT_DOUBLE_EQ(mid.tear, 0.08 * 0.6);
}

TEST(BlendProfiles, AFractionOutsideZeroToOneIsRefused) {
  const auto novice = training::skill_profile("novice");
  for (const double f : {-0.1, 1.5, std::nan("")}) {
    const InputError e = test_support::error_of([&] { training::blend_profiles(novice, novice, f); });
    EXPECT_EQ(e.field(), "f");
    EXPECT_NE(std::string(e.what()).find("from 0 to 1"), std::string::npos) << e.what();
  }
}

TEST(LearningCurve, RisesMonotonicallyTowardsItsPlateauAndNeverPassesIt) {
  for (const double plateau : {1.0, 0.5}) {
    const auto t = learner(3.0, plateau, 7);
    EXPECT_EQ(training::learning_progress(t, 0), 0.0);
    double previous = 0.0;
    for (int attempt = 1; attempt <= 60; ++attempt) {
      const double p = training::learning_progress(t, attempt);
      EXPECT_GT(p, previous) << "attempt " << attempt;
      EXPECT_LT(p, plateau) << "attempt " << attempt;
      previous = p;
    }
    EXPECT_GT(previous, 0.99 * plateau);  // 60 attempts at rate 3: within 1% of the plateau
  }
}

TEST(LearningCurve, WithoutVariationItIsTheNegativeExponential) {
  auto t = learner(4.0, 0.8, 1);
  t.practice_variation = 0.0;
  for (const int n : {1, 4, 10}) EXPECT_DOUBLE_EQ(training::learning_progress(t, n), 0.8 * (1.0 - std::exp(-n / 4.0)));
}

TEST(LearningCurve, AFastLearnerIsAheadOfASlowOne) {
  const auto fast = learner(2.0, 1.0, 3), slow = learner(8.0, 1.0, 3);
  for (int attempt = 1; attempt <= 20; ++attempt) {
    EXPECT_GT(training::learning_progress(fast, attempt), training::learning_progress(slow, attempt));
  }
}

TEST(LearningCurve, SameSeedSameCurveOtherSeedOtherCurve) {
  const auto a = learner(3.0, 1.0, 11), b = learner(3.0, 1.0, 11), c = learner(3.0, 1.0, 12);
  bool differs = false;
  for (int attempt = 0; attempt <= 15; ++attempt) {
    EXPECT_EQ(training::learning_progress(a, attempt), training::learning_progress(b, attempt));
    EXPECT_EQ(numeric_fields(training::skill_at_attempt(a, attempt)), numeric_fields(training::skill_at_attempt(b, attempt)));
    EXPECT_EQ(training::attempt_seed(a, attempt), training::attempt_seed(b, attempt));
    differs = differs || training::learning_progress(a, attempt) != training::learning_progress(c, attempt);
  }
  EXPECT_TRUE(differs);
  std::set<std::uint64_t> seeds;
  for (int attempt = 0; attempt < 50; ++attempt) seeds.insert(training::attempt_seed(a, attempt));
  EXPECT_EQ(seeds.size(), 50u);
}

TEST(LearningCurve, SkillStartsAtTheStartAndAPlateauStopsShortOfTheGoal) {
  const auto t = learner(2.0, 0.5, 5);
  EXPECT_EQ(numeric_fields(training::skill_at_attempt(t, 0)), numeric_fields(t.start));
  EXPECT_EQ(training::skill_at_attempt(t, 0).name, "novice");
  const auto late = training::skill_at_attempt(t, 200);
  // Half way from the novice's 0.25 missed grasps to the expert's 0: 0.125, never less.
  EXPECT_NEAR(late.missed_grasp, 0.125, 1e-6);
  EXPECT_GT(late.missed_grasp, 0.125 - 1e-12);
  EXPECT_EQ(late.name.rfind("novice->expert 0.50", 0), 0u) << late.name;
}

TEST(SyntheticTrainee, BadParametersNameTheFieldAndTheRange) {
  auto t = learner(0.0, 1.0, 1);
  EXPECT_EQ(test_support::error_of([&] { training::check_synthetic_trainee(t, "cohort.json"); }).field(), "learning_rate");
  t = learner(2.0, 1.5, 1);
  const InputError plateau = test_support::error_of([&] { training::check_synthetic_trainee(t, "cohort.json"); });
  EXPECT_EQ(plateau.field(), "plateau");
  EXPECT_EQ(plateau.source(), "cohort.json");
  EXPECT_NE(std::string(plateau.what()).find("from 0 to 1"), std::string::npos);
  t = learner(2.0, 1.0, 1);
  t.practice_variation = -0.2;
  EXPECT_EQ(test_support::error_of([&] { training::check_synthetic_trainee(t, "x"); }).field(), "practice_variation");
  EXPECT_NO_THROW(training::check_synthetic_trainee(learner(2.0, 1.0, 1), "x"));
}

TEST(SyntheticTrainee, TheDemoCohortHasItsFourKinds) {
  const auto cohort = training::demo_cohort(1);
  ASSERT_EQ(cohort.size(), 4u);
  std::set<std::uint64_t> seeds;
  for (const auto& t : cohort) {
    EXPECT_NO_THROW(training::check_synthetic_trainee(t, "demo"));
    seeds.insert(t.seed);
  }
  EXPECT_EQ(seeds.size(), 4u);
  // Fast ahead of slow; the plateau short of the goal; the expert an expert from the first attempt.
  EXPECT_GT(training::learning_progress(cohort[0], 5), training::learning_progress(cohort[1], 5));
  EXPECT_LT(cohort[2].plateau, 1.0);
  EXPECT_EQ(numeric_fields(training::skill_at_attempt(cohort[3], 0)), numeric_fields(training::skill_profile("expert")));
  EXPECT_NE(training::demo_cohort(2)[0].seed, cohort[0].seed);
}

TEST(CohortExercises, TheOptionNamesIdsAllOrNone) {
  EXPECT_EQ(training::cohort_exercise_ids("tie-single-throw", ties()), std::vector<std::string>{"tie-single-throw"});
  EXPECT_EQ(training::cohort_exercise_ids("all", ties()).size(), ties().exercises.size());
  EXPECT_TRUE(training::cohort_exercise_ids("none", ties()).empty());
  EXPECT_EQ(training::cohort_exercise_ids("tie-square-knot,tie-single-throw", ties()).size(), 2u);
  const InputError unknown = test_support::error_of([] { training::cohort_exercise_ids("tie-single,tie-square-knot", ties()); });
  EXPECT_EQ(unknown.field(), "--cohort-exercises");
  EXPECT_NE(std::string(unknown.what()).find("there are: tie-single-throw"), std::string::npos) << unknown.what();
  EXPECT_EQ(test_support::error_of([] { training::cohort_exercise_ids("tie-single-throw,", ties()); }).field(), "--cohort-exercises");
  // An exercise that ties no knot has nothing for the policy to do.
  const auto fls = curriculum::load_curriculum(kRoot + "/data/curricula/fls-knot-tying.json");
  const InputError no_knot = test_support::error_of([&] { training::cohort_exercise_ids("thread-handling", fls); });
  EXPECT_NE(std::string(no_knot.what()).find("ties no knot"), std::string::npos) << no_knot.what();
}

// Two trainees, two attempts each at the single throw and one more (about 3 s an attempt, 15 s in all): stored like any
// trainee's attempts, and the expert's scores above the novice's.
TEST(Cohort, TwoTraineesTrainIntoTheDatabaseAndTheExpertScoresHigher) {
  if (kSanitizerBuild) GTEST_SKIP() << "whole sessions: run in the Release build";
  const auto dir = std::filesystem::temp_directory_path() / ("lapknot-cohort-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  db::Database database = db::Database::open((dir / "cohort.db").string());

  training::SyntheticTrainee expert = learner(1.0, 1.0, 21);
  expert.name = "expert-like", expert.external_id = "syn-expert";
  expert.start = training::skill_profile("expert");
  training::SyntheticTrainee novice = learner(50.0, 0.2, 22);  // learns hardly at all in two attempts
  novice.name = "novice-like", novice.external_id = "syn-novice";

  training::CohortOptions options;
  options.cohort = "test-cohort";
  options.exercise_ids = {"tie-single-throw"};
  options.max_attempts = 2;
  options.recordings_dir = dir / "recordings";
  int reported = 0;
  options.on_attempt = [&](const training::SyntheticTrainee&, const db::Trainee&, int, const training::TrainResult&) { ++reported; };
  const auto members = training::train_cohort(database, ties(), {expert, novice}, options);

  ASSERT_EQ(members.size(), 2u);
  EXPECT_EQ(reported, 4);
  std::vector<double> means;
  for (const auto& m : members) {
    ASSERT_EQ(m.curves.size(), 1u);
    const auto& curve = m.curves[0];
    EXPECT_EQ(curve.scores.size(), 2u);  // five passes make proficiency: two attempts cannot
    EXPECT_FALSE(curve.proficient);
    EXPECT_EQ(m.trainee.cohort, "test-cohort");
    db::AttemptFilter filter;
    filter.trainee_id = m.trainee.id;
    const auto stored = database.list_attempts(filter);
    ASSERT_EQ(stored.size(), 2u);
    for (std::size_t k = 0; k < stored.size(); ++k) {
      EXPECT_EQ(stored[k].record.exercise_id, "tie-single-throw");
      EXPECT_DOUBLE_EQ(stored[k].record.score, curve.scores[k]);
      EXPECT_EQ(stored[k].record.passed, curve.passed[k]);
      // The device names the policy, the plan, the skill of that attempt and its seed.
      EXPECT_EQ(stored[k].record.device_left.rfind("policy:single:" + curve.skill_names[k] + ":", 0), 0u) << stored[k].record.device_left;
      EXPECT_TRUE(std::filesystem::exists(stored[k].record.recording_path));
      // Run faster than real time, each attempt still starts after the one before ended.
      if (k > 0) {
        const auto ms = [](db::TimePoint t) { return std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count(); };
        EXPECT_GE(ms(stored[k].record.started_at), ms(stored[k - 1].record.ended_at)) << "attempt " << k << " (ms since the epoch)";
      }
    }
    EXPECT_EQ(curve.times_s.size(), 2u);
    EXPECT_EQ(training::curve_text(curve).rfind("scores ", 0), 0u);
    const auto progress = database.get_progress(m.trainee.id, "tie-single-throw");
    ASSERT_TRUE(progress.has_value());
    EXPECT_EQ(progress->attempts, 2);
    means.push_back(std::accumulate(curve.scores.begin(), curve.scores.end(), 0.0) / 2.0);
  }
  EXPECT_EQ(members[0].curves[0].skill_names.front(), "expert");
  EXPECT_EQ(members[1].curves[0].skill_names.front(), "novice");
  EXPECT_GT(means[0], means[1]) << "expert-like " << means[0] << ", novice-like " << means[1];
  EXPECT_GT(means[0], 50.0);  // the expert ties the single throw and passes

  // The same cohort again goes on where it stopped: the same trainee, its curve from attempt 2 on.
  options.max_attempts = 1;
  const auto again = training::train_cohort(database, ties(), {expert}, options);
  EXPECT_EQ(again[0].trainee.id, members[0].trainee.id);
  ASSERT_EQ(again[0].curves[0].skill_names.size(), 1u);
  EXPECT_EQ(again[0].curves[0].skill_names[0], "expert");
  EXPECT_EQ(database.list_attempts({}).size(), 5u);
  std::filesystem::remove_all(dir);
}
