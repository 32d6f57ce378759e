#pragma once
// Proficiency and unlocking, from the ordered pass/fail history of each exercise.
//
// Rule {consecutive: c, additional: a} (Ritter/Scott): the criteria are met c times in a row, and
// after that run a further a times (these need not be in a row). A fail before the run is
// complete restarts the run; after it, fails only delay. Proficiency is permanent once reached.
// Only the first practice_cap attempts count: the cap is the most repetitions the curriculum
// allows before an instructor must step in. An exercise opens when all its prerequisites are
// proficient.
#include <map>
#include <string>
#include <vector>

#include "lapknot/curriculum/curriculum.hpp"

namespace lapknot::curriculum {

struct ProficiencyProgress {
  bool proficient = false;
  int attempts_to_proficiency = 0;  // 1-based attempt that made it proficient; 0 if not yet
  int attempts_counted = 0;         // min(history size, practice cap)
  int current_run = 0;              // passes in a row toward `consecutive` (== consecutive once done)
  bool run_complete = false;
  int additional_passes = 0;        // passes after the run, toward `additional`
  int passes_still_needed = 0;      // the fewest further passes that would make it proficient
  int remaining_practice = 0;       // practice_cap - attempts_counted, at least 0
  bool practice_cap_reached = false;
  bool still_reachable = true;      // passes_still_needed <= remaining_practice
};

// history: pass (true) or fail (false) of each attempt, oldest first.
ProficiencyProgress evaluate_proficiency(const ProficiencyRule& rule, int practice_cap, const std::vector<bool>& history);

// Guidance fading (GuidancePlan): where a trainee stands, from the exercise's attempts in order,
// each with the guidance level it ran at (0: unguided) and whether it passed. A stage is done after
// `passes` passed attempts at its level made while the trainee was at it; attempts at another level
// (an instructor's override) leave the stage as it is. Only unguided attempts count towards
// proficiency: pass the history of those to evaluate_proficiency.
struct GuidedAttempt {
  double level = 0;
  bool passed = false;
};
struct GuidanceProgress {
  std::size_t stage = 0;   // index into plan.stages
  double level = 0;        // that stage's level
  int passes_at_stage = 0; // passed attempts at it so far
  int passes_to_next = 0;  // still needed to move on (0 on the last stage)
};
GuidanceProgress guidance_progress(const GuidancePlan& plan, const std::vector<GuidedAttempt>& history);

enum class ExerciseStatus { locked, open, proficient };
const char* to_string(ExerciseStatus status);

struct ExerciseState {
  std::string exercise_id;
  ExerciseStatus status = ExerciseStatus::locked;
  ProficiencyProgress progress;
  std::vector<std::string> missing_prerequisites;  // not yet proficient (why it is locked)
};

// One state per exercise, in curriculum order. Missing histories are empty.
std::vector<ExerciseState> evaluate_curriculum(const Curriculum& curriculum,
                                               const std::map<std::string, std::vector<bool>>& history);

// The first open exercise that may still be practised (cap not reached), or null.
const ExerciseState* next_open_exercise(const std::vector<ExerciseState>& states);

// Exercises locked in `before` and open or proficient in `after` (both from evaluate_curriculum).
std::vector<std::string> newly_unlocked(const std::vector<ExerciseState>& before, const std::vector<ExerciseState>& after);

}  // namespace lapknot::curriculum
