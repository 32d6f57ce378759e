// lapknot assess RECORDING --exercise ID [--curriculum FILE]: metrics and score of a recorded
// attempt, by replaying it (bit for bit) and scoring it under the exercise's current rubric.
#include <iostream>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/training/attempt.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::assess_command {
namespace {

int assess_command(const Args& input) {
  Args args = input;
  const curriculum::Curriculum c = load_curriculum_option(args);
  const std::string exercise_id = take_option(args, "--exercise");
  const std::string scene = take_option(args, "--scene");
  // The database names the installation whose key checks the recording's signature.
  const std::string key_path = training::recording_key_path(take_database_path(args));
  const bool require_signature = take_flag(args, "--require-signature");
  expect_positionals(args, 1, "one recording file");
  const curriculum::Exercise& exercise = exercise_option(c, exercise_id);
  // A signature that does not verify is refused (InputError, exit 3); an unsigned recording is
  // scored with a warning, or refused with --require-signature.
  const bool verified = training::verify_recording_signature(args[0], key_path);
  if (!verified) {
    const std::string why = "the recording is unsigned (written before lapknot signed recordings, or without a key): "
                            "where it came from cannot be checked";
    if (require_signature) throw InputError(args[0], "signature", "is missing (--require-signature): " + why);
    std::cerr << "warning: " << args[0] << ": " << why << "\n";
  }
  const auto info = training::recording_info(args[0]);
  if (!info.complete) throw InputError(args[0], "end record", info.incomplete_reason() + "; an attempt cut short is not scored");
  training::SessionResult session = training::run_session(training::replay_spec(args[0], scene));
  const training::Assessment a = training::assess_session(session, exercise);
  nlohmann::json out = training::assessment_json(a, session, exercise);
  out["recording"] = args[0];
  out["signature"] = verified ? "verified" : "unsigned";
  out["curriculum"] = {{"id", c.id}, {"content_hash", c.content_hash}};
  if (info.final_state_hash) out["replay_matches_recording"] = *info.final_state_hash == session.state_hash;
  std::cout << out.dump(2) << "\n";
  return kOk;
}

const Registrar registrar({"assess", "metrics and score of a recorded attempt, as JSON",
                           "usage: lapknot assess RECORDING --exercise ID [--curriculum FILE] [--scene SCENE.json] [--db PATH]\n"
                           "                      [--require-signature]\n\n"
                           "Replays the recording through the same physics (bit for bit), measures every metric\n"
                           "(docs/metrics.md), pulls the knot to test its security, and scores the attempt under the\n"
                           "exercise's rubric as it is now in the curriculum file: change the rubric and assess again\n"
                           "to re-score without the trainee. A recording cut short (no end record) is refused (exit 3).\n"
                           "A signed recording must verify with the installation's key (--db PATH: the database's key,\n"
                           "PATH.key, default lapknot.db.key; or $LAPKNOT_KEY): one changed after it was written or\n"
                           "signed with another installation's key is refused (exit 3). An unsigned one is scored with\n"
                           "a warning (\"signature\": \"unsigned\"), or refused with --require-signature.",
                           assess_command});

}  // namespace
}  // namespace lapknot::cli::assess_command
