// lapknot assess RECORDING --exercise ID [--curriculum FILE]: metrics and score of a recorded
// attempt, by replaying it (bit for bit) and scoring it under the exercise's current rubric.
#include <iostream>

#include "command.hpp"
#include "lapknot/training/attempt.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::assess_command {
namespace {

int assess_command(const Args& input) {
  Args args = input;
  const curriculum::Curriculum c = load_curriculum_option(args);
  const std::string exercise_id = take_option(args, "--exercise");
  const std::string scene = take_option(args, "--scene");
  expect_positionals(args, 1, "one recording file");
  const curriculum::Exercise& exercise = exercise_option(c, exercise_id);
  const auto info = training::recording_info(args[0]);
  if (!info.complete) throw InputError(args[0], "end record", info.incomplete_reason() + "; an attempt cut short is not scored");
  training::SessionResult session = training::run_session(training::replay_spec(args[0], scene));
  const training::Assessment a = training::assess_session(session, exercise);
  nlohmann::json out = training::assessment_json(a, session, exercise);
  out["recording"] = args[0];
  out["curriculum"] = {{"id", c.id}, {"content_hash", c.content_hash}};
  if (info.final_state_hash) out["replay_matches_recording"] = *info.final_state_hash == session.state_hash;
  std::cout << out.dump(2) << "\n";
  return kOk;
}

const Registrar registrar({"assess", "metrics and score of a recorded attempt, as JSON",
                           "usage: lapknot assess RECORDING --exercise ID [--curriculum FILE] [--scene SCENE.json]\n\n"
                           "Replays the recording through the same physics (bit for bit), measures every metric\n"
                           "(docs/metrics.md), pulls the knot to test its security, and scores the attempt under the\n"
                           "exercise's rubric as it is now in the curriculum file: change the rubric and assess again\n"
                           "to re-score without the trainee. A recording cut short (no end record) is refused (exit 3).",
                           assess_command});

}  // namespace
}  // namespace lapknot::cli::assess_command
