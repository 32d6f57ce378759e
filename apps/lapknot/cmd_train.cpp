// lapknot train: run the trainee's next open exercise, store the attempt, print the score with its
// reasons and what unlocked.
#include <algorithm>
#include <iostream>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/training/attempt.hpp"
#include "progress.hpp"
#include "recordings_cli.hpp"
#include "session_cli.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::train_command {
namespace {

void print_result(const training::TrainResult& r, const curriculum::Curriculum& c) {
  const auto& s = r.assessment.score;
  const curriculum::Exercise* e = c.find(r.exercise_id);
  std::printf("attempt %lld: %s: score %.1f / 100, %s\n", static_cast<long long>(r.attempt_id), e ? e->title.c_str() : r.exercise_id.c_str(),
              s.score, s.passed ? "PASSED" : "not passed");
  std::printf("  time %.1f s, knot %s\n", s.time, std::string(to_string(r.knot_type)).c_str());
  for (const auto& reason : s.reasons) std::printf("  - %s\n", reason.c_str());
  if (r.guidance_level > 0 || r.guidance_stage) {
    std::printf("  guidance: level %.2f", r.guidance_level);
    if (r.guidance_stage && e && e->guidance) {
      // The stage the attempt ran at, and what is left of it now that the attempt counted.
      const auto& stage = *r.guidance_stage;
      const bool counted = s.passed && r.guidance_level == stage.level;
      const int left = stage.passes_to_next - (counted ? 1 : 0);
      std::printf(" (stage %zu of %zu", stage.stage + 1, e->guidance->stages.size());
      if (stage.passes_to_next > 0 && left > 0) std::printf(": %d more pass%s at it to move on", left, left == 1 ? "" : "es");
      if (stage.passes_to_next > 0 && left == 0) std::printf(": done, the next attempt is at stage %zu", stage.stage + 2);
      std::printf(")");
    }
    const auto& g = r.session.guidance;
    std::printf("; on %.1f s, deviation from the reference max %.1f mm%s\n",
                static_cast<double>(std::max(g[0].guided_ticks, g[1].guided_ticks)) * r.session.tick,
                1e3 * std::max(g[0].deviation_max_m, g[1].deviation_max_m),
                r.guidance_level > 0 ? " (a guided attempt: not towards proficiency)" : "");
  }
  std::printf("  exercise status: %s\n", curriculum::to_string(r.status));
  for (const auto& u : r.unlocked) std::printf("  unlocked: %s\n", u.c_str());
  std::printf("  recording: %s\n", r.recording_path.c_str());
}

int train_command(const Args& input) {
  Args args = input;
  const std::string db_path = take_database_path(args);
  const curriculum::Curriculum c = load_curriculum_option(args);
  const std::string trainee_ref = take_option(args, "--trainee");
  training::TrainOptions options;
  options.devices[0] = take_option(args, "--left");
  options.devices[1] = take_option(args, "--right");
  options.exercise_id = take_option(args, "--exercise");
  options.paced = take_flag(args, "--realtime");
  if (const std::string duration = take_option(args, "--duration"); !duration.empty()) {
    options.max_duration = parse_session_duration(duration);
  }
  options.discard_if_ended_early = take_flag(args, "--discard-on-interrupt");
  const std::string end_on_goal = take_option(args, "--end-on-goal");
  const bool quiet = take_flag(args, "--quiet");
  if (const std::string guidance = take_option(args, "--guidance"); !guidance.empty()) {
    options.guidance = training::parse_guidance_choice(guidance);
  }
  options.guidance_reference = take_option(args, "--guidance-reference");
  if (!options.guidance_reference.empty() && options.guidance_reference != "planned") {
    throw InputError("command line", "--guidance-reference", "'" + options.guidance_reference + "': allowed: planned");
  }
  const std::string plan = take_option(args, "--tie");
  const std::string skill = take_option(args, "--skill");
  const std::string seed = take_option(args, "--seed");
  expect_positionals(args, 0, "no positional arguments");
  if (!plan.empty() || !skill.empty() || !seed.empty()) {
    if (!options.devices[0].empty() || !options.devices[1].empty()) {
      throw InputError("command line", "--tie", "the virtual trainee drives both instruments: give --tie/--skill/--seed without --left/--right");
    }
    training::VirtualTrainee v;
    v.plan = plan == "exercise" ? "" : plan;
    if (!v.plan.empty()) training::parse_throw_plan(v.plan);  // a bad plan is refused before the session
    v.skill = training::skill_profile(skill.empty() ? "expert" : skill);
    v.seed = parse_seed_option(seed);
    options.virtual_trainee = v;
  } else if (options.devices[0].empty() && options.devices[1].empty()) {
    throw InputError("command line", "--left/--right",
                     "give the instruments (e.g. --left scripted:data/trajectories/thread-handling-expert-left.json), or "
                     "--tie for the virtual trainee");
  }
  refuse_unpaced_live_devices(options.devices, options.paced);
  options.end_on_goal = parse_end_on_goal(end_on_goal, options.devices);
  return run_with_database_errors([&] {
    db::Database database = open_database(db_path, DatabaseUse::kWrite);
    const db::Trainee trainee = resolve_trainee(database, trainee_ref);
    options.recordings_dir = recordings_dir(db_path);
    // The installation's key signs the recording (made at first use; docs/recording.md).
    const hw::RecordingKey key = hw::load_or_create_recording_key(training::recording_key_path(db_path));
    options.recording_key = &key;
    const SessionSignals signals;
    options.stop_signal = signals.flag();
    Progress progress(quiet);
    const double max_duration = options.max_duration > 0 ? options.max_duration : training::SessionSpec{}.max_duration;
    options.on_tick = progress.session_ticks("train: " + trainee.display_name, max_duration);
    const auto result = training::train(database, c, trainee, options);
    progress.finish();
    if (result.discarded) {
      std::printf("attempt not stored: the session was %s (--discard-on-interrupt); its recording was removed\n",
                  result.ended_early.c_str());
      return kOk;
    }
    print_result(result, c);
    std::printf("  session ended: %s%s%s\n", result.session.end_reason.c_str(), result.session.goal_text.empty() ? "" : ": ",
                result.session.goal_text.c_str());
    if (database.backend() == db::Backend::kPostgres) {
      // The attempt is stored; its recording's copy follows. A crash in between leaves the file on
      // this machine only: `lapknot db recordings` stores what the database lacks.
      upload_recordings(database, {database.get_attempt(result.attempt_id)->record});
      std::printf("  recording stored in the database\n");
    }
    return kOk;
  });
}

const Registrar registrar({"train", "run a trainee's next open exercise and store the attempt",
                           std::string("usage: lapknot train --trainee ID --left DEVICE --right DEVICE [--exercise ID]\n"
                                       "                    [--curriculum FILE] [--realtime] [--guidance off|stage|full] [--db PATH]\n"
                                       "                    [--guidance-reference planned]\n"
                                       "                    [--duration S] [--end-on-goal yes|no] [--discard-on-interrupt] [--quiet]\n"
                                       "       lapknot train --trainee ID --tie PLAN|exercise [--skill PROFILE] [--seed N] ...\n\n"
                                       "--tie: the virtual trainee ties the exercise's knot (PLAN \"exercise\") or PLAN (single, square,\n"
                                       "granny, surgeon, fls, or throws such as 2R,1L,1R) with the skill PROFILE (expert, intermediate,\n"
                                       "novice or a JSON file) and seed N (docs/ties.md, \"The virtual trainee\").\n"
                                       "Runs the next open exercise of the curriculum (or --exercise, if open), keeps the\n"
                                       "recording beside the database, scores the attempt, stores it with the progress it\n"
                                       "makes, and prints the score, its reasons and what unlocked. The recording is signed with the\n"
                                       "installation's key (DB.key beside a SQLite database, or $LAPKNOT_KEY; made at first use).\n"
                                       "--guidance: an exercise that declares guidance guides the hands towards its reference at\n"
                                       "the trainee's fading stage (stage, the default); off never guides, full guides at level 1\n"
                                       "(an instructor's override). Guided passes do not count towards proficiency\n"
                                       "(docs/curriculum.md, \"Guidance\").\n"
                                       "--guidance-reference planned: the reference is the virtual trainee's planned path for the\n"
                                       "exercise's knot instead of the exercise's own (its stages and gains still apply).\n"
                                       "--duration: the session ends after S seconds (default 600; the virtual trainee: the exercise's\n"
                                       "cutoff). It also ends when every device's stream ends, or on SIGINT (Ctrl-C) or SIGTERM: the\n"
                                       "force is ramped to zero, the recording closed and the attempt stored as incomplete (score 0,\n"
                                       "\"ended by the trainee (SIGINT) at T s\"); --discard-on-interrupt stores nothing and removes\n"
                                       "the recording. A live device (igtl:, igtl-listen:, xitact:) needs --realtime.\n"
                                       "--end-on-goal: the session ends 0.5 s after the exercise's goal is met (its knot tied and both\n"
                                       "instruments off the thread; the needle handed over as the rubric asks); default yes with a live\n"
                                       "device, no otherwise. A device's end button (bit 3, docs/devices.md) ends it as Ctrl-C does.\n"
                                       "Progress (each second of the session) goes to stderr; --quiet leaves it out.\n") +
                               kDbOptionHelp,
                           train_command});

}  // namespace
}  // namespace lapknot::cli::train_command
