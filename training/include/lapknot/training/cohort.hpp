#pragma once
// A synthetic cohort (issue 21.5): virtual trainees whose skill improves from attempt to attempt,
// trained through a curriculum by the tying policy (tying.hpp) and stored like any trainee's
// attempts, for the demo and for validity work (does the score tell the learners apart, does it
// rise along their curves).
//
// A synthetic trainee is a starting skill profile, a goal profile (usually the expert), a learning
// rate and a plateau. Its skill at an attempt is the blend of the two profiles at its learning
// progress, which follows a negative exponential in the attempts practised and levels off at the
// plateau: a trainee with plateau 0.5 never gets more than half way to the goal. Each attempt adds
// a seeded amount of practice (some attempts teach more than others), so the curve stays monotone
// and bounded while two trainees of one kind learn differently. The scores then vary by the
// policy's seeded errors on top. Everything is drawn with SplitMix64: same seed, same cohort.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/db/database.hpp"
#include "lapknot/training/attempt.hpp"
#include "lapknot/training/tying.hpp"

namespace lapknot::training {

// Every numeric field of the profile is interpolated, from + f (to - from); f = 1 gives `to`'s
// values exactly. The name says what it is: "novice->expert 0.40" (from's name at f = 0, to's at
// f = 1, the one name when both have it). Throws InputError("blend_profiles", "f", ...) for f outside [0, 1].
SkillProfile blend_profiles(const SkillProfile& from, const SkillProfile& to, double f);

struct SyntheticTrainee {
  std::string name;                  // display name, e.g. "Fay Fast (synthetic)"
  std::string external_id;           // the database's external id, e.g. "synthetic-fast"
  SkillProfile start;                // the skill at the first attempt
  SkillProfile goal;                 // what practice leads towards (the expert profile)
  double learning_rate = 5.0;        // attempts: after this many, 1 - 1/e of the way to the plateau
  double plateau = 1.0;              // the fraction of the way from start to goal ever reached, 0-1
  double practice_variation = 0.3;   // each attempt counts as 1 +- up to this much practice, 0-1
  std::uint64_t seed = 1;            // the practice draws and each attempt's tying seed
};

// InputError(source, "<field>", allowed range) for a rate <= 0 or > 1000, a plateau or a
// variation outside [0, 1].
void check_synthetic_trainee(const SyntheticTrainee& trainee, const std::string& source);

// The learning progress before attempt `attempt` (0: the first attempt, nothing practised yet):
// plateau * (1 - exp(-practice / learning_rate)), practice the seeded sum of the attempts before.
// Monotone in `attempt`, 0 at attempt 0, below the plateau always.
double learning_progress(const SyntheticTrainee& trainee, int attempt);

// The trainee's skill at attempt `attempt` (0-based): blend_profiles(start, goal, progress).
SkillProfile skill_at_attempt(const SyntheticTrainee& trainee, int attempt);

// The tying policy's seed for attempt `attempt`: distinct per attempt, fixed by the trainee's seed.
std::uint64_t attempt_seed(const SyntheticTrainee& trainee, int attempt);

// The demo's four: a fast learner and a slow learner (both novices at first), one who plateaus
// about half way from novice to expert, and one already an expert. `seed` varies them all.
std::vector<SyntheticTrainee> demo_cohort(std::uint64_t seed = 1);

struct CohortOptions {
  std::string cohort = "synthetic";               // the database cohort the trainees join
  std::vector<std::string> exercise_ids;           // in this order (cohort_exercise_ids)
  int max_attempts = 8;                            // per trainee and exercise (and at most its practice cap)
  std::filesystem::path recordings_dir;
  const hw::RecordingKey* recording_key = nullptr;  // signs each attempt's recording (TrainOptions); nullptr: unsigned
  // After each attempt (e.g. to print progress).
  std::function<void(const SyntheticTrainee&, const db::Trainee&, int attempt, const TrainResult&)> on_attempt;
};

struct CohortCurve {
  std::string exercise_id;
  std::vector<double> scores;                     // one per attempt, in order
  std::vector<bool> passed;
  std::vector<double> times_s;                    // the rubric's time of each attempt (s)
  std::vector<std::string> skill_names;           // the profile of each attempt ("novice->expert 0.40")
  bool proficient = false;
  int attempts_to_proficiency = 0;                // in this run; 0 when not proficient (or proficient before it)
  std::string skipped;                            // why it was not trained: "locked" (a prerequisite not proficient)
};

struct CohortMember {
  db::Trainee trainee;
  std::vector<CohortCurve> curves;                // one per exercise trained
};

// The exercises of an option: comma-separated ids of `curriculum`, "all" (every exercise), or
// "none" (empty). InputError("command line", field, ...) naming the ids there are for an unknown
// id, and for an exercise without a required knot or with one the policy cannot tie.
std::vector<std::string> cohort_exercise_ids(const std::string& text, const curriculum::Curriculum& curriculum,
                                             const std::string& field = "--cohort-exercises");

// Enrols each synthetic trainee (a new trainee row, or the one with its external id) and trains
// it with the virtual trainee (plan: each exercise's required knot) through the exercises, attempt
// after attempt at the skill of that attempt, until proficient on the exercise or max_attempts.
// Practice carries over: the attempt count of the learning curve runs across exercises.
// InputError for exercise ids cohort_exercise_ids refuses, or a bad trainee (check_synthetic_trainee).
std::vector<CohortMember> train_cohort(db::Database& database, const curriculum::Curriculum& curriculum,
                                       const std::vector<SyntheticTrainee>& trainees, const CohortOptions& options);

// One line of a learning curve: "scores 0 45P 78P; times 14.2 11.0 9.5 s", P after each pass.
std::string curve_text(const CohortCurve& curve);

}  // namespace lapknot::training
