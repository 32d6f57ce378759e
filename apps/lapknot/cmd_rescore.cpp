// lapknot rescore: re-score recorded attempts under the curriculum's current rubrics. The
// original scores stay; each new score is added as a rescore with its rubric version, and audited
// (rescore_cli.hpp, which `lapknot serve` shares).
#include <algorithm>
#include <iostream>
#include <set>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/training/attempt.hpp"
#include "progress.hpp"
#include "rescore_cli.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::rescore_command {
namespace {

int rescore_command(const Args& input) {
  Args args = input;
  const std::string db_path = take_database_path(args);
  const curriculum::Curriculum c = load_curriculum_option(args);
  const std::string trainee_ref = take_option(args, "--trainee");
  const std::string exercise_id = take_option(args, "--exercise");
  Progress progress(take_flag(args, "--quiet"));
  // Nobody logs in on the command line: the audit entries name the machine's account and --as.
  const db::AuditActor actor{std::nullopt, command_line_actor(take_option(args, "--as"))};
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
      const RescoreResult result = rescore_attempt(database, c, attempt, actor);
      switch (result.outcome) {
        case RescoreOutcome::kSkipped: ++skipped; break;
        case RescoreOutcome::kAlreadyScored: ++unchanged_rubric; break;
        case RescoreOutcome::kRefused:
          progress.note("attempt " + std::to_string(attempt.id) + ": " + result.message + "; not rescored");
          ++refused;
          break;
        case RescoreOutcome::kRescored:
          trainees.insert(attempt.record.trainee_id);
          changed += result.changed ? 1 : 0;
          break;
      }
    }
    progress.finish();
    // A changed pass can change what is proficient and what is unlocked.
    for (db::Id trainee : trainees) training::refresh_progress(database, c, trainee);
    std::printf("rescored %d attempt(s): %d changed score or pass, %d already scored under the current rubric, "
                "%d skipped (recording missing or exercise gone), %d refused (recording damaged, incomplete or its "
                "signature not verifying)\n",
                done - skipped - unchanged_rubric - refused, changed, unchanged_rubric, skipped, refused);
    return refused > 0 ? kBadInput : kOk;
  });
}

const Registrar registrar({"rescore", "re-score recorded attempts under the current rubrics",
                           std::string("usage: lapknot rescore [--trainee ID] [--exercise ID] [--curriculum FILE] [--as NAME] [--db PATH] [--quiet]\n\n"
                                       "Replays each attempt's recording, scores it under the rubric now in the curriculum,\n"
                                       "and stores the new score beside the original (which is never overwritten). Attempts\n"
                                       "already scored under that rubric version are skipped. A recording whose bytes no longer\n"
                                       "match the checksum stored with its attempt, that is incomplete, or whose signature does not\n"
                                       "verify with the installation's key (DB.key, or $LAPKNOT_KEY), is refused by name\n"
                                       "and the others are rescored; the exit status is then 3. Each rescore is in the audit log\n"
                                       "with this machine's account and --as NAME (who you are), if given. A line per attempt on\n"
                                       "stderr shows the progress (rewritten in place on a terminal); --quiet leaves it out.\n") +
                               kDbOptionHelp,
                           rescore_command});

}  // namespace
}  // namespace lapknot::cli::rescore_command
