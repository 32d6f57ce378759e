#include "lapknot/training/cohort.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "lapknot/common/error.hpp"
#include "lapknot/common/splitmix.hpp"
#include "lapknot/curriculum/proficiency.hpp"

namespace lapknot::training {

namespace {

// Linear from a to b; exactly b at f = 1 (a + (b - a) need not round to b).
double cohort_lerp(double a, double b, double f) { return f >= 1.0 ? b : a + f * (b - a); }

std::string blend_name(const SkillProfile& from, const SkillProfile& to, double f) {
  if (f <= 0.0 || from.name == to.name) return from.name;  // an expert staying an expert is "expert"
  if (f >= 1.0) return to.name;
  char fraction[16];
  std::snprintf(fraction, sizeof fraction, " %.2f", f);
  return from.name + "->" + to.name + fraction;
}

// Separate streams of one trainee's seed: the practice of each attempt, and each attempt's tie.
constexpr std::uint64_t kPracticeStream = 0x70726163746963ull;  // "practic"
constexpr std::uint64_t kTieStream = 0x746965ull;                // "tie"

}  // namespace

SkillProfile blend_profiles(const SkillProfile& from, const SkillProfile& to, double f) {
  if (!(f >= 0.0 && f <= 1.0)) {
    throw InputError("blend_profiles", "f", "must be a number from 0 to 1 (the fraction of the way from '" + from.name + "' to '" +
                                                to.name + "'), found " + std::to_string(f));
  }
  // A field added to SkillProfile must be blended here too.
  static_assert(sizeof(SkillProfile) == sizeof(std::string) + 17 * sizeof(double), "blend the new SkillProfile field");
  SkillProfile s;
  s.name = blend_name(from, to, f);
  s.tempo = cohort_lerp(from.tempo, to.tempo, f);
  s.tempo_jitter = cohort_lerp(from.tempo_jitter, to.tempo_jitter, f);
  s.tremor_m = cohort_lerp(from.tremor_m, to.tremor_m, f);
  s.tremor_hz_min = cohort_lerp(from.tremor_hz_min, to.tremor_hz_min, f);
  s.tremor_hz_max = cohort_lerp(from.tremor_hz_max, to.tremor_hz_max, f);
  s.wander_m = cohort_lerp(from.wander_m, to.wander_m, f);
  s.aim_m = cohort_lerp(from.aim_m, to.aim_m, f);
  s.hesitation_rate = cohort_lerp(from.hesitation_rate, to.hesitation_rate, f);
  s.hesitation_s = cohort_lerp(from.hesitation_s, to.hesitation_s, f);
  s.target_tension_N = cohort_lerp(from.target_tension_N, to.target_tension_N, f);
  s.overshoot = cohort_lerp(from.overshoot, to.overshoot, f);
  s.missed_grasp = cohort_lerp(from.missed_grasp, to.missed_grasp, f);
  s.dropped_tail = cohort_lerp(from.dropped_tail, to.dropped_tail, f);
  s.wrong_sense = cohort_lerp(from.wrong_sense, to.wrong_sense, f);
  s.air_knot = cohort_lerp(from.air_knot, to.air_knot, f);
  s.tear = cohort_lerp(from.tear, to.tear, f);
  // give_up_s 0 means "never gives up", which has no number to interpolate towards: between a
  // limit and none the nearer end's is taken.
  const bool both_limited = from.give_up_s > 0 && to.give_up_s > 0;
  s.give_up_s = both_limited ? cohort_lerp(from.give_up_s, to.give_up_s, f) : (f < 0.5 ? from.give_up_s : to.give_up_s);
  return s;
}

void check_synthetic_trainee(const SyntheticTrainee& t, const std::string& source) {
  const std::string who = t.name.empty() ? std::string("synthetic trainee") : t.name;
  if (!(t.learning_rate > 0.0 && t.learning_rate <= 1000.0)) {
    throw InputError(source, "learning_rate", who + ": must be a number of attempts above 0 and at most 1000, found " +
                                                  std::to_string(t.learning_rate));
  }
  if (!(t.plateau >= 0.0 && t.plateau <= 1.0)) {
    throw InputError(source, "plateau", who + ": must be a fraction from 0 to 1, found " + std::to_string(t.plateau));
  }
  if (!(t.practice_variation >= 0.0 && t.practice_variation <= 1.0)) {
    throw InputError(source, "practice_variation", who + ": must be a fraction from 0 to 1, found " +
                                                       std::to_string(t.practice_variation));
  }
}

// Surgical learning curves are commonly modelled as a negative exponential: performance rises
// quickly over the first cases and then levels off at a plateau, each case adding a shrinking
// share of what is left to learn (a common choice in the learning-curve literature on
// laparoscopic skills, where the number of cases to the plateau is the quantity compared).
// Here the performance is the fraction of the way from the starting profile to the goal.
double learning_progress(const SyntheticTrainee& t, int attempt) {
  SplitMix64 draws(scrambled_seed(t.seed ^ kPracticeStream));
  double practice = 0.0;
  for (int k = 0; k < attempt; ++k) practice += 1.0 + t.practice_variation * (2.0 * draws.uniform() - 1.0);
  return t.plateau * (1.0 - std::exp(-practice / t.learning_rate));
}

SkillProfile skill_at_attempt(const SyntheticTrainee& t, int attempt) {
  return blend_profiles(t.start, t.goal, learning_progress(t, attempt));
}

std::uint64_t attempt_seed(const SyntheticTrainee& t, int attempt) {
  return scrambled_seed(scrambled_seed(t.seed ^ kTieStream) + static_cast<std::uint64_t>(attempt));
}

std::vector<SyntheticTrainee> demo_cohort(std::uint64_t seed) {
  const SkillProfile novice = skill_profile("novice");
  const SkillProfile expert = skill_profile("expert");
  auto member = [&](const char* name, const char* id, const SkillProfile& start, double rate, double plateau, std::uint64_t k) {
    SyntheticTrainee t;
    t.name = name;
    t.external_id = id;
    t.start = start;
    t.goal = expert;
    t.learning_rate = rate;
    t.plateau = plateau;
    t.seed = scrambled_seed(seed * 4 + k);
    return t;
  };
  return {member("Fay Fast (synthetic)", "synthetic-fast", novice, 2.0, 1.0, 0),
          member("Sam Slow (synthetic)", "synthetic-slow", novice, 8.0, 1.0, 1),
          member("Pat Plateau (synthetic)", "synthetic-plateau", novice, 2.5, 0.5, 2),
          member("Eve Expert (synthetic)", "synthetic-expert", expert, 1.0, 1.0, 3)};
}

namespace {

// The exercises named, checked: each in the curriculum, each tying a knot the policy has a plan for.
std::vector<const curriculum::Exercise*> checked_exercises(const curriculum::Curriculum& c, const std::vector<std::string>& ids,
                                                           const std::string& field) {
  std::vector<const curriculum::Exercise*> out;
  for (const std::string& id : ids) {
    const curriculum::Exercise* e = c.find(id);
    if (!e) {
      std::string known;
      for (const auto& x : c.exercises) known += (known.empty() ? "" : ", ") + x.id;
      throw InputError("command line", field, "no exercise '" + id + "' in " + c.file + " (there are: " + known + "; or all, or none)");
    }
    if (!e->required_knot) {
      throw InputError("command line", field, "exercise '" + id + "' of " + c.file + " ties no knot: the synthetic cohort trains exercises with a required_knot");
    }
    plan_for_knot(e->required_knot, c.file + ": exercise " + e->id);  // a knot the policy cannot tie is refused up front
    out.push_back(e);
  }
  return out;
}

const curriculum::ExerciseState& state_of(const std::vector<curriculum::ExerciseState>& states, const std::string& id) {
  for (const auto& s : states) {
    if (s.exercise_id == id) return s;
  }
  throw std::logic_error("cohort: exercise '" + id + "' missing from the curriculum's states");
}

db::Trainee enrol(db::Database& database, const SyntheticTrainee& t, const std::string& cohort) {
  if (!t.external_id.empty()) {
    if (auto existing = database.find_trainee_by_external_id(t.external_id)) return *existing;
  }
  db::TraineeDef def{t.name, cohort, std::nullopt};
  if (!t.external_id.empty()) def.external_id = t.external_id;
  return database.add_trainee(def);
}

}  // namespace

std::vector<std::string> cohort_exercise_ids(const std::string& text, const curriculum::Curriculum& curriculum, const std::string& field) {
  std::vector<std::string> ids;
  if (text == "none") return ids;
  if (text == "all") {
    for (const auto& e : curriculum.exercises) ids.push_back(e.id);
  } else {
    std::size_t at = 0;
    while (at <= text.size()) {
      const std::size_t comma = std::min(text.find(',', at), text.size());
      ids.push_back(text.substr(at, comma - at));
      if (ids.back().empty()) throw InputError("command line", field, "'" + text + "': give exercise ids separated by commas, all, or none");
      at = comma + 1;
    }
  }
  checked_exercises(curriculum, ids, field);
  return ids;
}

std::vector<CohortMember> train_cohort(db::Database& database, const curriculum::Curriculum& curriculum,
                                       const std::vector<SyntheticTrainee>& trainees, const CohortOptions& options) {
  if (options.max_attempts < 1) throw InputError("command line", "--cohort-attempts", "must be at least 1");
  for (const auto& t : trainees) check_synthetic_trainee(t, "synthetic cohort");
  const auto exercises = checked_exercises(curriculum, options.exercise_ids, "--cohort-exercises");
  std::vector<CohortMember> members;
  for (const SyntheticTrainee& t : trainees) {
    CohortMember member{enrol(database, t, options.cohort), {}};
    // Practice already stored (a demo run again on its database) counts: the curve goes on.
    db::AttemptFilter mine;
    mine.trainee_id = member.trainee.id;
    int practised = static_cast<int>(database.list_attempts(mine).size());
    for (const curriculum::Exercise* e : exercises) {
      CohortCurve curve;
      curve.exercise_id = e->id;
      const int cap = std::min(options.max_attempts, e->practice_cap);
      const auto before = curriculum::evaluate_curriculum(curriculum, pass_history(database, member.trainee.id, curriculum));
      const auto& state = state_of(before, e->id);
      curve.proficient = state.status == curriculum::ExerciseStatus::proficient;
      if (state.status == curriculum::ExerciseStatus::locked) curve.skipped = "locked";
      for (int k = 0; !curve.proficient && curve.skipped.empty() && k < cap; ++k) {
        TrainOptions train_options;
        train_options.virtual_trainee = VirtualTrainee{"", skill_at_attempt(t, practised), attempt_seed(t, practised)};
        train_options.recordings_dir = options.recordings_dir;
        train_options.recording_key = options.recording_key;
        train_options.exercise_id = e->id;
        const TrainResult r = train(database, curriculum, member.trainee, train_options);
        ++practised;
        curve.scores.push_back(r.assessment.score.score);
        curve.passed.push_back(r.assessment.score.passed);
        curve.times_s.push_back(r.assessment.score.time);
        curve.skill_names.push_back(train_options.virtual_trainee->skill.name);
        if (r.status == curriculum::ExerciseStatus::proficient) {
          curve.proficient = true;
          curve.attempts_to_proficiency = static_cast<int>(curve.scores.size());
        }
        if (options.on_attempt) options.on_attempt(t, member.trainee, k + 1, r);
      }
      member.curves.push_back(std::move(curve));
    }
    members.push_back(std::move(member));
  }
  return members;
}

std::string curve_text(const CohortCurve& curve) {
  std::string scores = "scores", times = "times";
  char one[32];
  for (std::size_t k = 0; k < curve.scores.size(); ++k) {
    std::snprintf(one, sizeof one, " %.0f%s", curve.scores[k], curve.passed[k] ? "P" : "");
    scores += one;
    std::snprintf(one, sizeof one, " %.1f", curve.times_s[k]);
    times += one;
  }
  return scores + "; " + times + " s";
}

}  // namespace lapknot::training
