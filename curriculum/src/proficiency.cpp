#include "lapknot/curriculum/proficiency.hpp"

#include <algorithm>

namespace lapknot::curriculum {

ProficiencyProgress evaluate_proficiency(const ProficiencyRule& rule, int practice_cap, const std::vector<bool>& history) {
  ProficiencyProgress p;
  const int cap = std::max(practice_cap, 0);
  p.attempts_counted = std::min(static_cast<int>(history.size()), cap);
  for (int i = 0; i < p.attempts_counted && !p.proficient; ++i) {
    const bool passed = history[static_cast<std::size_t>(i)];
    if (!p.run_complete) {
      p.current_run = passed ? p.current_run + 1 : 0;
      if (p.current_run >= rule.consecutive) p.run_complete = true;
    } else if (passed) {
      ++p.additional_passes;
    }
    if (p.run_complete && p.additional_passes >= rule.additional) {
      p.proficient = true;
      p.attempts_to_proficiency = i + 1;
    }
  }
  p.passes_still_needed = p.proficient ? 0
                          : p.run_complete
                              ? rule.additional - p.additional_passes
                              : (rule.consecutive - p.current_run) + rule.additional;
  p.remaining_practice = std::max(cap - p.attempts_counted, 0);
  p.practice_cap_reached = p.attempts_counted >= cap;
  p.still_reachable = p.passes_still_needed <= p.remaining_practice;
  return p;
}

const char* to_string(ExerciseStatus status) {
  switch (status) {
    case ExerciseStatus::locked: return "locked";
    case ExerciseStatus::open: return "open";
    case ExerciseStatus::proficient: return "proficient";
  }
  return "unknown";
}

std::vector<ExerciseState> evaluate_curriculum(const Curriculum& curriculum,
                                               const std::map<std::string, std::vector<bool>>& history) {
  static const std::vector<bool> kNoAttempts;
  std::vector<ExerciseState> states;
  states.reserve(curriculum.exercises.size());
  for (const Exercise& exercise : curriculum.exercises) {
    ExerciseState state;
    state.exercise_id = exercise.id;
    auto it = history.find(exercise.id);
    state.progress = evaluate_proficiency(exercise.proficiency, exercise.practice_cap,
                                          it == history.end() ? kNoAttempts : it->second);
    states.push_back(std::move(state));
  }
  // Unlocking needs only the prerequisites' proficiency, which depends on nothing but their own
  // history, so one pass after computing all progress suffices (and cycles cannot matter).
  for (std::size_t i = 0; i < states.size(); ++i) {
    ExerciseState& state = states[i];
    for (const std::string& id : curriculum.exercises[i].prerequisites) {
      auto prerequisite = std::find_if(states.begin(), states.end(),
                                       [&](const ExerciseState& s) { return s.exercise_id == id; });
      if (prerequisite == states.end() || !prerequisite->progress.proficient) state.missing_prerequisites.push_back(id);
    }
    if (state.progress.proficient) state.status = ExerciseStatus::proficient;
    else if (state.missing_prerequisites.empty()) state.status = ExerciseStatus::open;
    else state.status = ExerciseStatus::locked;
  }
  return states;
}

const ExerciseState* next_open_exercise(const std::vector<ExerciseState>& states) {
  for (const ExerciseState& s : states)
    if (s.status == ExerciseStatus::open && !s.progress.practice_cap_reached) return &s;
  return nullptr;
}

std::vector<std::string> newly_unlocked(const std::vector<ExerciseState>& before, const std::vector<ExerciseState>& after) {
  std::vector<std::string> ids;
  for (const ExerciseState& now : after) {
    if (now.status == ExerciseStatus::locked) continue;
    auto was = std::find_if(before.begin(), before.end(),
                            [&](const ExerciseState& s) { return s.exercise_id == now.exercise_id; });
    if (was != before.end() && was->status == ExerciseStatus::locked) ids.push_back(now.exercise_id);
  }
  return ids;
}

GuidanceProgress guidance_progress(const GuidancePlan& plan, const std::vector<GuidedAttempt>& history) {
  GuidanceProgress out;
  if (plan.stages.empty()) return out;
  for (const GuidedAttempt& attempt : history) {
    if (out.stage + 1 >= plan.stages.size()) break;  // the last stage: nothing further to fade
    const GuidanceStage& stage = plan.stages[out.stage];
    if (!attempt.passed || attempt.level != stage.level) continue;
    if (++out.passes_at_stage >= stage.passes) {
      ++out.stage;
      out.passes_at_stage = 0;
    }
  }
  out.level = plan.stages[out.stage].level;
  out.passes_to_next = out.stage + 1 < plan.stages.size() ? plan.stages[out.stage].passes - out.passes_at_stage : 0;
  return out;
}

}  // namespace lapknot::curriculum
