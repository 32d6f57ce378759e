// The virtual trainee over seeds (issue 21; docs/ties.md, "The virtual trainee"): rates, never one
// run. Each test is one cohort (a scene, a plan, a profile, seeds 1..N), run once in its own
// process; the assertions are the issue's: an expert ties the planned knot in at least 95% of the
// seeds with no physics fault and no breakage, and a novice's failures are the ones its profile
// makes, recognised by the assessment as failures.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/training/attempt.hpp"
#include "lapknot/training/tying.hpp"
#include "lapknot/training/validity.hpp"

using namespace lapknot;

namespace {

// Seeds per cohort: docs/ties.md measures 40 with `lapknot ties`; the tests take fewer (the tie
// tests are most of CI's time), 20 for an expert's rate (95%: at most one seed short) and 30 for a
// novice's error rates.
constexpr int kExpertSeeds = 20, kNoviceSeeds = 30;
// The square knot on the long-end scene: 29 of 40 seeds before the hand that eases (docs/ties.md),
// 18 of these 20 after it (11 of seeds 1-12 and 7 of 13-20); at p = 0.9 a 20-seed count has a
// standard deviation of 1.3, and the floor is two below the count.
constexpr int kSquareFloor = 15;
const std::string kRoot = LAPKNOT_SOURCE_DIR;

struct Outcome {
  std::uint64_t seed = 0;
  bool as_planned = false, broken = false;
  std::uint64_t faults = 0;
  std::string knot;
  training::PolicyLog log;
  double score = 0;
  bool passed = false;
  std::vector<std::string> reasons;
  double time = 0;
};

// The cohort, each session assessed under `exercise_id` of the instrument-ties curriculum.
std::vector<Outcome> cohort(const std::string& scene, const std::string& plan, const std::string& skill,
                            const std::string& exercise_id, int seeds) {
  const curriculum::Curriculum c = curriculum::load_curriculum(kRoot + "/data/curricula/instrument-ties.json");
  const curriculum::Exercise* exercise = c.find(exercise_id);
  EXPECT_NE(exercise, nullptr);
  std::vector<Outcome> out;
  for (int k = 1; k <= seeds; ++k) {
    training::TieResult r = training::run_tie(kRoot + "/data/scenes/" + scene, training::parse_throw_plan(plan),
                                              training::skill_profile(skill), static_cast<std::uint64_t>(k));
    Outcome o;
    o.seed = static_cast<std::uint64_t>(k);
    o.as_planned = r.as_planned;
    for (const auto& e : r.session.events) o.broken = o.broken || e.kind == hw::EventKind::breakage;
    o.faults = r.session.stats.physics_faults;
    o.knot = to_string(r.session.knot.final.type);
    o.log = r.log;
    if (exercise) {
      const training::Assessment a = training::assess_session(r.session, *exercise);
      o.score = a.score.score;
      o.passed = a.score.passed;
      o.reasons = a.score.reasons;
      o.time = a.score.time;
    }
    out.push_back(std::move(o));
  }
  return out;
}

std::string describe(const Outcome& o) {
  return "seed " + std::to_string(o.seed) + ": " + o.knot + (o.broken ? ", torn" : "") + ", " +
         std::to_string(o.faults) + " faults, errors: " + o.log.describe();
}

void expect_expert_rate(const std::vector<Outcome>& runs) {
  int tied = 0;
  for (const Outcome& o : runs) {
    tied += o.as_planned;
    EXPECT_EQ(o.faults, 0u) << describe(o);
    if (!o.as_planned) std::printf("not as planned: %s\n", describe(o).c_str());
  }
  // At least 95% of the seeds.
  const int seeds = static_cast<int>(runs.size());
  EXPECT_GE(tied, static_cast<int>(std::ceil(0.95 * seeds))) << tied << " of " << seeds << " tied as planned";
}

}  // namespace

TEST(VirtualTrainee, ExpertTiesTheSingleThrowOnTheShortTailScene) {
  expect_expert_rate(cohort("instrument-tie.json", "single", "expert", "tie-single-throw", kExpertSeeds));
}

TEST(VirtualTrainee, ExpertTiesTheSingleThrowOnTheLongEndScene) {
  expect_expert_rate(cohort("instrument-tie-long.json", "single", "expert", "tie-single-throw", kExpertSeeds));
}

// Knots of two throws: the second throw with the tail held through the wrap (docs/ties.md, "The
// virtual trainee"). Not yet the issue's 95%; the floor is the rate measured over 40 seeds less
// about two standard deviations of a 20-seed count, so a change that loses it fails here.
TEST(VirtualTrainee, ExpertTiesTheSquareKnotOnTheLongEndSceneAtTheMeasuredRate) {
  const auto runs = cohort("instrument-tie-long.json", "square", "expert", "tie-square-knot", kExpertSeeds);
  int tied = 0, squares = 0;
  for (const Outcome& o : runs) {
    tied += o.as_planned;
    squares += o.knot == "square";
    // No tie of the expert ends in a blow-up, whatever its knot.
    EXPECT_EQ(o.faults, 0u) << describe(o);
    if (!o.as_planned) std::printf("not as planned: %s\n", describe(o).c_str());
    // The assessment agrees with the knot: a square passes the knot check, anything else fails.
    if (o.knot != "square") {
      EXPECT_FALSE(o.passed) << describe(o);
    }
  }
  EXPECT_GE(tied, kSquareFloor) << tied << " of " << runs.size() << " tied as planned";
  EXPECT_GE(squares, tied);
}

// The double first throw the held way (docs/ties.md, "The double first throw held"): 27 of 40
// seeds measured, where the searched C-loop's double tied none of 8. In 12 seeds that is 8.1, with a
// standard deviation of 1.6; the floor is two below. Scored under the surgeon's knot exercise only
// because a double overhand alone is no exercise: the score is not looked at.
constexpr int kDoubleSeeds = 12, kDoubleFloor = 5;
TEST(VirtualTrainee, ExpertTiesTheDoubleFirstThrowOnTheLongEndSceneAtTheMeasuredRate) {
  const auto runs = cohort("instrument-tie-long.json", "2R", "expert", "tie-surgeons-knot", kDoubleSeeds);
  int tied = 0;
  for (const Outcome& o : runs) {
    tied += o.as_planned;
    if (!o.as_planned) std::printf("not as planned: %s\n", describe(o).c_str());
    // A failed double is a knot the classifier names (an overhand, no knot), never a session the
    // fault limit ended (1 of the 40 measured seeds had 7 faults, and went on).
    EXPECT_LT(o.faults, 50u) << describe(o);
    if (o.as_planned) {
      EXPECT_EQ(o.knot, "double-overhand") << describe(o);
      EXPECT_FALSE(o.broken) << describe(o);
    }
  }
  EXPECT_GE(tied, kDoubleFloor) << tied << " of " << runs.size() << " tied as planned";
}

TEST(VirtualTrainee, NovicesFailuresAreItsErrorsAndAreScoredAsFailures) {
  const auto runs = cohort("instrument-tie.json", "single", "novice", "tie-single-throw", kNoviceSeeds);
  const training::SkillProfile novice = training::skill_profile("novice");
  int missed = 0, dropped = 0, loose = 0, torn_pulls = 0, tied = 0;
  for (const Outcome& o : runs) {
    missed += o.log.missed_grasps > 0;
    dropped += o.log.dropped_tail;
    loose += o.log.air_knot;
    torn_pulls += o.log.tear_pull;
    tied += o.as_planned;
    EXPECT_EQ(o.faults, 0u) << describe(o);
    // The assessment sees each failure for what it is: no overhand, no pass; a tear, score 0 with
    // the tear as its first reason.
    if (o.knot != "overhand") {
      EXPECT_FALSE(o.passed) << describe(o);
      EXPECT_EQ(o.score, 0.0) << describe(o);
    }
    if (o.broken) {
      ASSERT_FALSE(o.reasons.empty()) << describe(o);
      EXPECT_NE(o.reasons[0].find("suture broken"), std::string::npos) << o.reasons[0];
    }
    // A dropped tail is never a throw: the tail was not pulled through.
    if (o.log.dropped_tail) {
      EXPECT_NE(o.knot, "overhand") << describe(o);
    }
  }
  // The errors come at the profile's rates: within three standard deviations of the binomial
  // count over the seeds (each is drawn once per throw, here one throw).
  const auto within = [&](int count, double p, const char* what) {
    const double mean = kNoviceSeeds * p, sd = std::sqrt(kNoviceSeeds * p * (1 - p));
    EXPECT_NEAR(count, mean, 3 * sd + 0.5) << what << ": " << count << " of " << kNoviceSeeds << " at rate " << p;
  };
  within(missed, novice.missed_grasp, "missed grasps");
  within(dropped, novice.dropped_tail, "dropped tails");
  within(loose, novice.air_knot, "throws left loose");
  within(torn_pulls, novice.tear, "pulls to tearing");
  // A novice ties less often than the expert's 95%, but ties: the profile is a trainee, not noise.
  EXPECT_LT(tied, static_cast<int>(std::ceil(0.95 * kNoviceSeeds)));
  EXPECT_GT(tied, kNoviceSeeds / 4);
}

// Issue 22.6: the single throw's rubric (version 2: cutoff 30 s, pass line 8 s, tremor penalised
// and capped) meets the validity targets on seeds it was not set on. It was set on seeds 1-20
// (docs/validity.md); here seeds 201-212 of the expert and the novice: d >= 2 on the score, at
// least 90% of the experts pass, at most 20% of the novices.
TEST(VirtualTrainee, TheSingleThrowScoreTellsAnExpertFromANoviceOnUnseenSeeds) {
  const curriculum::Curriculum ties = curriculum::load_curriculum(kRoot + "/data/curricula/instrument-ties.json");
  const curriculum::Exercise& exercise = *ties.find("tie-single-throw");
  std::vector<training::ValidityAttempt> attempts;
  for (const char* profile : {"expert", "novice"}) {
    for (std::uint64_t seed = 201; seed <= 212; ++seed) attempts.push_back(training::validity_attempt(exercise, profile, seed));
  }
  const training::ValiditySummary summary = training::summarise_validity(exercise.id, attempts);
  EXPECT_GE(summary.total.d, 2.0) << training::validity_markdown(summary);
  EXPECT_GE(summary.passes.at("expert"), 11) << "of 12";
  EXPECT_LE(summary.passes.count("novice") ? summary.passes.at("novice") : 0, 2) << "of 12";
}

// The C-loop's wrap looked at (docs/ties.md, "The wrap looked at"): on the long-end scene, seed 6,
// the expert's first orbit slips off the left's jaw tips (the loop is pierced once by the left's
// axis, not twice) and no knot would form. The hand sees it, winds again nearer the hinge, and the
// throw is tied, with the redone wrap in its log.
TEST(VirtualTrainee, AnOrbitThatSlipsOffTheJawsIsWoundAgainAndTheThrowTied) {
  const training::TieResult r = training::run_tie(kRoot + "/data/scenes/instrument-tie-long.json", training::parse_throw_plan("single"),
                                                  training::skill_profile("expert"), 6);
  EXPECT_GE(r.log.rewraps, 1) << r.log.describe();
  bool seen = false;
  for (const std::string& p : r.log.phases) seen = seen || p.find("slipped off the jaws; wraps again") != std::string::npos;
  EXPECT_TRUE(seen);
  EXPECT_TRUE(r.as_planned) << r.session.knot.final.type;
  EXPECT_EQ(r.session.stats.physics_faults, 0u);
}
