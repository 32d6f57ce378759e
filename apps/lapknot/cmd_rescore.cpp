// lapknot rescore: re-score recorded attempts under the curriculum's current rubrics. The
// original scores stay; each new score is added as a rescore with its rubric version.
#include <iostream>
#include <set>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/training/attempt.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::rescore_command {
namespace {

int rescore_command(const Args& input) {
  Args args = input;
  const std::string db_path = take_database_path(args);
  const curriculum::Curriculum c = load_curriculum_option(args);
  const std::string trainee_ref = take_option(args, "--trainee");
  const std::string exercise_id = take_option(args, "--exercise");
  expect_positionals(args, 0, "no positional arguments");
  return run_with_database_errors([&] {
    db::Database database = open_database(db_path, false);
    db::AttemptFilter filter;
    if (!trainee_ref.empty()) filter.trainee_id = resolve_trainee(database, trainee_ref).id;
    if (!exercise_id.empty()) filter.exercise_id = exercise_id;
    const auto attempts = database.list_attempts(filter);
    int done = 0, changed = 0, skipped = 0;
    std::set<db::Id> trainees;
    for (const db::Attempt& attempt : attempts) {
      ++done;
      const curriculum::Exercise* e = c.find(attempt.record.exercise_id);
      std::fprintf(stderr, "\rrescore [%-30s] %d/%zu", std::string(30 * done / std::max<std::size_t>(1, attempts.size()), '#').c_str(),
                   done, attempts.size());
      if (!e || !std::filesystem::exists(attempt.record.recording_path)) {
        ++skipped;
        continue;
      }
      training::SessionResult session = training::run_session(training::replay_spec(attempt.record.recording_path));
      const training::Assessment a = training::assess_session(session, *e);
      db::ScoreVersion version;
      version.rubric_version = std::to_string(e->rubric.version);
      version.score = a.score.score;
      version.passed = a.score.passed;
      version.score_breakdown = nlohmann::json::parse(assess::to_json_text(a.score, -1));
      version.scored_at = std::chrono::time_point_cast<db::TimePoint::duration>(std::chrono::system_clock::now());
      database.add_rescore(attempt.id, version);
      trainees.insert(attempt.record.trainee_id);
      if (std::abs(version.score - attempt.effective_score()) > 1e-9 || version.passed != attempt.effective_passed()) ++changed;
    }
    std::fprintf(stderr, "\n");
    // A changed pass can change what is proficient and what is unlocked.
    for (db::Id trainee : trainees) training::refresh_progress(database, c, trainee);
    std::printf("rescored %d attempt(s): %d changed score or pass, %d skipped (recording missing or exercise gone)\n",
                done - skipped, changed, skipped);
    return kOk;
  });
}

const Registrar registrar({"rescore", "re-score recorded attempts under the current rubrics",
                           std::string("usage: lapknot rescore [--trainee ID] [--exercise ID] [--curriculum FILE] [--db PATH]\n\n"
                                       "Replays each attempt's recording, scores it under the rubric now in the curriculum,\n"
                                       "and stores the new score beside the original (which is never overwritten).\n") +
                               kDbOptionHelp,
                           rescore_command});

}  // namespace
}  // namespace lapknot::cli::rescore_command
