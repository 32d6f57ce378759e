// lapknot rescore: re-score recorded attempts under the curriculum's current rubrics. The
// original scores stay; each new score is added as a rescore with its rubric version.
#include <algorithm>
#include <iostream>
#include <set>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/training/attempt.hpp"
#include "progress.hpp"
#include "recordings_cli.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::rescore_command {
namespace {

// Why a stored attempt's recording cannot be re-scored, or "": its bytes must be the ones stored
// with the attempt (their checksum), and it must be complete.
std::string recording_problem(const db::Attempt& attempt, const std::string& path) {
  const std::string now = training::recording_checksum(path);
  if (now != attempt.record.recording_checksum) {
    return "does not match the checksum stored with the attempt (stored " + attempt.record.recording_checksum + ", now " +
           now + "): the file was changed or damaged since; restore it from a backup";
  }
  try {
    if (const auto info = training::recording_info(path); !info.complete) return info.incomplete_reason();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Whether the attempt already has a score under this rubric version (recorded or rescored).
bool scored_under(const db::Attempt& attempt, const std::string& rubric_version) {
  if (attempt.record.rubric_version == rubric_version) return true;
  return std::any_of(attempt.rescores.begin(), attempt.rescores.end(),
                     [&](const db::ScoreVersion& v) { return v.rubric_version == rubric_version; });
}

int rescore_command(const Args& input) {
  Args args = input;
  const std::string db_path = take_database_path(args);
  const curriculum::Curriculum c = load_curriculum_option(args);
  const std::string trainee_ref = take_option(args, "--trainee");
  const std::string exercise_id = take_option(args, "--exercise");
  Progress progress(take_flag(args, "--quiet"));
  expect_positionals(args, 0, "no positional arguments");
  return run_with_database_errors([&] {
    db::Database database = open_database(db_path, DatabaseUse::kWrite);
    db::AttemptFilter filter;
    if (!trainee_ref.empty()) filter.trainee_id = resolve_trainee(database, trainee_ref).id;
    if (!exercise_id.empty()) filter.exercise_id = exercise_id;
    const auto attempts = database.list_attempts(filter);
    int done = 0, changed = 0, skipped = 0, unchanged_rubric = 0, refused = 0;
    std::set<db::Id> trainees;
    for (const db::Attempt& attempt : attempts) {
      ++done;
      std::string step = "rescore: attempt ";
      step += std::to_string(attempt.id) + " (" + std::to_string(done) + " of " + std::to_string(attempts.size()) + ")";
      progress.step(step);
      const std::string recording = local_recording(database, attempt.record);
      const curriculum::Exercise* e = c.find(attempt.record.exercise_id);
      if (!e || !std::filesystem::exists(recording)) {
        ++skipped;
        continue;
      }
      if (const std::string problem = recording_problem(attempt, recording); !problem.empty()) {
        progress.note("attempt " + std::to_string(attempt.id) + ": " + recording + ": " + problem + "; not rescored");
        ++refused;
        continue;
      }
      const std::string rubric_version = std::to_string(e->rubric.version);
      if (scored_under(attempt, rubric_version)) {
        ++unchanged_rubric;
        continue;
      }
      training::SessionResult session = training::run_session(training::replay_spec(recording));
      const training::Assessment a = training::assess_session(session, *e);
      db::ScoreVersion version;
      version.rubric_version = rubric_version;
      version.score = a.score.score;
      version.passed = a.score.passed;
      version.score_breakdown = nlohmann::json::parse(assess::to_json_text(a.score, -1));
      version.scored_at = std::chrono::time_point_cast<db::TimePoint::duration>(std::chrono::system_clock::now());
      database.add_rescore(attempt.id, version);
      trainees.insert(attempt.record.trainee_id);
      if (std::abs(version.score - attempt.effective_score()) > 1e-9 || version.passed != attempt.effective_passed()) ++changed;
    }
    progress.finish();
    // A changed pass can change what is proficient and what is unlocked.
    for (db::Id trainee : trainees) training::refresh_progress(database, c, trainee);
    std::printf("rescored %d attempt(s): %d changed score or pass, %d already scored under the current rubric, "
                "%d skipped (recording missing or exercise gone), %d refused (recording damaged or incomplete)\n",
                done - skipped - unchanged_rubric - refused, changed, unchanged_rubric, skipped, refused);
    return refused > 0 ? kBadInput : kOk;
  });
}

const Registrar registrar({"rescore", "re-score recorded attempts under the current rubrics",
                           std::string("usage: lapknot rescore [--trainee ID] [--exercise ID] [--curriculum FILE] [--db PATH] [--quiet]\n\n"
                                       "Replays each attempt's recording, scores it under the rubric now in the curriculum,\n"
                                       "and stores the new score beside the original (which is never overwritten). Attempts\n"
                                       "already scored under that rubric version are skipped. A recording whose bytes no longer\n"
                                       "match the checksum stored with its attempt, or that is incomplete, is refused by name\n"
                                       "and the others are rescored; the exit status is then 3. A line per attempt on stderr shows\n"
                                       "the progress (rewritten in place on a terminal); --quiet leaves it out.\n") +
                               kDbOptionHelp,
                           rescore_command});

}  // namespace
}  // namespace lapknot::cli::rescore_command
