#pragma once
// Rescoring one stored attempt under its exercise's rubric as the curriculum has it now, shared by
// `lapknot rescore` (every attempt a filter selects) and `lapknot serve` (one attempt, from an
// instructor's browser), so that both check, replay, score and audit the same way. The recording
// must be the one stored with the attempt (its checksum) and complete; the original score is never
// overwritten: Database::add_rescore adds the new one beside it, with its audit entry.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "lapknot/common/error.hpp"
#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/db/database.hpp"
#include "lapknot/training/attempt.hpp"
#include "recordings_cli.hpp"

namespace lapknot::cli {

enum class RescoreOutcome {
  kRescored,
  kAlreadyScored,  // it has a score under the exercise's current rubric version already
  kSkipped,        // the exercise is not in the curriculum, or the recording is on neither this machine nor the database
  kRefused,        // the recording is not the attempt's (another checksum), is incomplete, or its signature does not verify
};

struct RescoreResult {
  RescoreOutcome outcome = RescoreOutcome::kSkipped;
  std::string message;   // for a person: the new score, or why there is none
  bool changed = false;  // the new score or pass differs from the effective one before
};

// Why a stored attempt's recording cannot be re-scored, or "": its bytes must be the ones stored
// with the attempt (their checksum), it must be complete, and a signed one must verify with the
// installation's key at key_path.
inline std::string recording_problem(const db::Attempt& attempt, const std::string& path, const std::string& key_path) {
  const std::string now = training::recording_checksum(path);
  if (now != attempt.record.recording_checksum) {
    return "does not match the checksum stored with the attempt (stored " + attempt.record.recording_checksum + ", now " +
           now + "): the file was changed or damaged since; restore it from a backup";
  }
  try {
    if (const auto info = training::recording_info(path); !info.complete) return info.incomplete_reason();
    // Signed: it must verify with this installation's key. Unsigned (stored before lapknot signed
    // recordings): the stored checksum above is what ties it to the attempt.
    training::verify_recording_signature(path, key_path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Whether the attempt already has a score under this rubric version (recorded or rescored).
inline bool scored_under(const db::Attempt& attempt, const std::string& rubric_version) {
  if (attempt.record.rubric_version == rubric_version) return true;
  return std::any_of(attempt.rescores.begin(), attempt.rescores.end(),
                     [&](const db::ScoreVersion& v) { return v.rubric_version == rubric_version; });
}

// A rescore in three steps, so that `lapknot serve` can replay without holding the database:
// plan (reads: the recording, its checks, the rubric), replay (no database), store (one write
// transaction, which refuses a rubric version the attempt has gained meanwhile).
struct RescorePlan {
  std::optional<RescoreResult> refused;  // set: nothing to replay, and why
  std::string recording;
  const curriculum::Exercise* exercise = nullptr;
  std::string rubric_version;
};

inline RescorePlan plan_rescore(db::Database& database, const curriculum::Curriculum& curriculum,
                                const db::Attempt& attempt) {
  RescorePlan plan;
  plan.recording = local_recording(database, attempt.record);
  plan.exercise = curriculum.find(attempt.record.exercise_id);
  if (!plan.exercise) {
    plan.refused = {RescoreOutcome::kSkipped, "exercise " + attempt.record.exercise_id + " is not in " + curriculum.file};
    return plan;
  }
  if (!std::filesystem::exists(plan.recording)) {
    plan.refused = {RescoreOutcome::kSkipped, "the recording " + plan.recording + " is on neither this machine nor the database"};
    return plan;
  }
  const std::string key_path = training::recording_key_path(database.path());
  if (const std::string problem = recording_problem(attempt, plan.recording, key_path); !problem.empty()) {
    plan.refused = {RescoreOutcome::kRefused, plan.recording + ": " + problem};
    return plan;
  }
  plan.rubric_version = std::to_string(plan.exercise->rubric.version);
  if (scored_under(attempt, plan.rubric_version)) {
    plan.refused = {RescoreOutcome::kAlreadyScored,
                    "attempt " + std::to_string(attempt.id) + " is scored under rubric " + plan.rubric_version +
                        " already, the one " + curriculum.file + " has for " + plan.exercise->id};
  }
  return plan;
}

// The replay and its score (touches no database). Precondition: the plan was not refused.
inline db::ScoreVersion replay_score(const RescorePlan& plan) {
  training::SessionResult session = training::run_session(training::replay_spec(plan.recording));
  const training::Assessment a = training::assess_session(session, *plan.exercise);
  db::ScoreVersion version;
  version.rubric_version = plan.rubric_version;
  version.score = a.score.score;
  version.passed = a.score.passed;
  version.score_breakdown = nlohmann::json::parse(assess::to_json_text(a.score, -1));
  version.scored_at = std::chrono::time_point_cast<db::TimePoint::duration>(std::chrono::system_clock::now());
  return version;
}

// Stores the score (with its audit entry and, given `progress`, the progress it changes, in one
// transaction). A score under this rubric version stored since the plan (another rescore of the
// same attempt: another server, or `lapknot rescore`) wins: this one is kAlreadyScored, nothing stored.
inline RescoreResult store_rescore(db::Database& database, const db::Attempt& attempt, const db::ScoreVersion& version,
                                   const db::AuditActor& actor, const db::Database::ProgressFromStored& progress = {}) {
  try {
    database.add_rescore(attempt.id, version, actor, progress);
  } catch (const InputError& e) {
    if (e.field() != "attempt_scores.rubric_version") throw;
    return {RescoreOutcome::kAlreadyScored, "attempt " + std::to_string(attempt.id) + " was scored under rubric " +
                                                version.rubric_version + " by another rescore meanwhile; nothing stored"};
  }
  char text[96];
  std::snprintf(text, sizeof text, "rescored under rubric %s: %.1f, %s", version.rubric_version.c_str(), version.score,
                version.passed ? "passed" : "failed");
  const bool changed =
      std::abs(version.score - attempt.effective_score()) > 1e-9 || version.passed != attempt.effective_passed();
  return {RescoreOutcome::kRescored, text, changed};
}

// Replays the attempt's recording, scores it under its exercise's rubric in `curriculum` and stores
// the score (audited as by `actor`). Progress is the caller's to refresh (training::refresh_progress),
// once per trainee after a batch.
inline RescoreResult rescore_attempt(db::Database& database, const curriculum::Curriculum& curriculum,
                                     const db::Attempt& attempt, const db::AuditActor& actor) {
  const RescorePlan plan = plan_rescore(database, curriculum, attempt);
  if (plan.refused) return *plan.refused;
  return store_rescore(database, attempt, replay_score(plan), actor);
}

}  // namespace lapknot::cli
