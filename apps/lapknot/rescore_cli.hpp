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
#include <string>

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

// Replays the attempt's recording, scores it under its exercise's rubric in `curriculum` and stores
// the score (audited as by `actor`). Progress is the caller's to refresh (training::refresh_progress),
// once per trainee after a batch.
inline RescoreResult rescore_attempt(db::Database& database, const curriculum::Curriculum& curriculum,
                                     const db::Attempt& attempt, const db::AuditActor& actor) {
  const std::string recording = local_recording(database, attempt.record);
  const curriculum::Exercise* e = curriculum.find(attempt.record.exercise_id);
  if (!e) {
    return {RescoreOutcome::kSkipped, "exercise " + attempt.record.exercise_id + " is not in " + curriculum.file};
  }
  if (!std::filesystem::exists(recording)) {
    return {RescoreOutcome::kSkipped, "the recording " + recording + " is on neither this machine nor the database"};
  }
  const std::string key_path = training::recording_key_path(database.path());
  if (const std::string problem = recording_problem(attempt, recording, key_path); !problem.empty()) {
    return {RescoreOutcome::kRefused, recording + ": " + problem};
  }
  const std::string rubric_version = std::to_string(e->rubric.version);
  if (scored_under(attempt, rubric_version)) {
    return {RescoreOutcome::kAlreadyScored,
            "attempt " + std::to_string(attempt.id) + " is scored under rubric " + rubric_version + " already, the one " +
                curriculum.file + " has for " + e->id};
  }
  training::SessionResult session = training::run_session(training::replay_spec(recording));
  const training::Assessment a = training::assess_session(session, *e);
  db::ScoreVersion version;
  version.rubric_version = rubric_version;
  version.score = a.score.score;
  version.passed = a.score.passed;
  version.score_breakdown = nlohmann::json::parse(assess::to_json_text(a.score, -1));
  version.scored_at = std::chrono::time_point_cast<db::TimePoint::duration>(std::chrono::system_clock::now());
  database.add_rescore(attempt.id, version, actor);
  char text[96];
  std::snprintf(text, sizeof text, "rescored under rubric %s: %.1f, %s", rubric_version.c_str(), version.score,
                version.passed ? "passed" : "failed");
  const bool changed =
      std::abs(version.score - attempt.effective_score()) > 1e-9 || version.passed != attempt.effective_passed();
  return {RescoreOutcome::kRescored, text, changed};
}

}  // namespace lapknot::cli
