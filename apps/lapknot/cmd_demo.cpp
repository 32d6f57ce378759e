// lapknot demo: the README's main command. A demo database in a local file, two demo trainees, the
// first exercise of the bundled curriculum trained with scripted instruments (an expert and a
// novice trajectory), then the square knot tied in the full simulation by each (the expert's tie
// the novice's economy-of-motion reference), and the cohort HTML report.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/db/postgres.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/training/attempt.hpp"
#include "lapknot/training/cohort.hpp"
#include "progress.hpp"
#include "recordings_cli.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::demo_command {
namespace {

std::string trajectory(const std::string& name, const char* side) {
  return "scripted:" + std::string(LAPKNOT_SOURCE_DIR) + "/data/trajectories/" + name + "-" + side + ".json";
}

void print_attempt(const db::Trainee& trainee, int k, const training::TrainResult& r) {
  std::printf("demo: %-20s attempt %d of %s: score %5.1f %s", trainee.display_name.c_str(), k, r.exercise_id.c_str(),
              r.assessment.score.score, r.assessment.score.passed ? "passed" : "not passed");
  if (r.knot_type != KnotType::kUnknot) std::printf(", %s tied", std::string(to_string(r.knot_type)).c_str());
  if (const auto economy = r.assessment.metrics.value("economy.path_length"); economy && std::isfinite(*economy)) {
    std::printf(", path %.2f times the expert's", *economy);
  }
  for (const auto& reason : r.assessment.score.reasons) std::printf("; %s", reason.c_str());
  for (const auto& u : r.unlocked) std::printf("; unlocked %s", u.c_str());
  std::printf("\n");
}

int whole_option(const std::string& text, const std::string& option, int min, int max) {
  const auto value = parse_whole_number(text);
  if (!value || *value < min || *value > max) {
    throw InputError("command line", option, "expects a whole number from " + std::to_string(min) + " to " + std::to_string(max) +
                                                 ", got '" + text + "'");
  }
  return static_cast<int>(*value);
}

void print_cohort_member(const training::SyntheticTrainee& t, const training::CohortMember& m) {
  for (const auto& curve : m.curves) {
    std::printf("demo: %-24s %s: %s", t.name.c_str(), curve.exercise_id.c_str(),
                curve.scores.empty() ? "no attempts" : training::curve_text(curve).c_str());
    if (curve.attempts_to_proficiency > 0) std::printf("; proficient at attempt %d", curve.attempts_to_proficiency);
    else if (curve.proficient) std::printf("; proficient before");
    else if (!curve.skipped.empty()) std::printf("; %s", curve.skipped.c_str());
    else std::printf("; not yet proficient");
    if (!curve.skill_names.empty()) std::printf("; skill %s -> %s", curve.skill_names.front().c_str(), curve.skill_names.back().c_str());
    std::printf("\n");
  }
}

void train_synthetic_cohort(db::Database& database, const curriculum::Curriculum& ties, const std::vector<std::string>& exercises,
                            int max_attempts, std::uint64_t seed, const std::filesystem::path& recordings,
                            const hw::RecordingKey& key, Progress& progress) {
  const auto started = std::chrono::steady_clock::now();
  const std::vector<training::SyntheticTrainee> cohort = training::demo_cohort(seed);
  std::printf("demo: synthetic cohort: %zu virtual trainees, up to %d attempt%s an exercise; scores per attempt, P = passed\n",
              cohort.size(), max_attempts, max_attempts == 1 ? "" : "s");
  training::CohortOptions options;
  options.cohort = "demo-cohort";
  options.exercise_ids = exercises;
  options.max_attempts = max_attempts;
  options.recordings_dir = recordings;
  options.recording_key = &key;
  for (std::size_t k = 0; k < cohort.size(); ++k) {
    const training::SyntheticTrainee& t = cohort[k];
    std::string step = "demo: synthetic trainee ";
    step += std::to_string(k + 1) + " of " + std::to_string(cohort.size()) + ": " + t.name;
    progress.step(step);
    // One at a time, so each learning curve is printed as soon as it is done.
    const auto members = training::train_cohort(database, ties, {t}, options);
    progress.finish();
    print_cohort_member(t, members.front());
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::printf("demo: synthetic cohort trained in %.0f s\n", seconds);
}

int demo(const Args& input) {
  Args args = input;
  const std::string out_dir = take_option(args, "--out", "demo-output");
  const int repeats = static_cast<int>(parse_number(take_option(args, "--attempts", "5"), "--attempts", 1, 50));
  const std::string cohort_exercises = take_option(args, "--cohort-exercises", "tie-single-throw");
  const int cohort_attempts = whole_option(take_option(args, "--cohort-attempts", "8"), "--cohort-attempts", 1, 30);
  const std::uint64_t cohort_seed = parse_seed_option(take_option(args, "--cohort-seed", "1"), "--cohort-seed");
  const std::string db_option = take_option(args, "--db");
  Progress progress(take_flag(args, "--quiet"));
  expect_positionals(args, 0, "no positional arguments");
  const bool central = db::is_postgres_target(db_option);
  if (!db_option.empty() && !central) {
    throw InputError("command line", "--db", "the demo keeps its SQLite file in --out DIR; --db takes a PostgreSQL "
                                             "target (postgresql://USER@HOST[:PORT]/DBNAME), got '" + db_option + "'");
  }
  if (central) db::check_postgres_target(db_option);
  // Every input is checked before the old demo goes.
  const curriculum::Curriculum c = curriculum::load_curriculum(default_curriculum());
  const curriculum::Curriculum ties = curriculum::load_curriculum(std::string(LAPKNOT_SOURCE_DIR) + "/data/curricula/instrument-ties.json");
  const std::vector<std::string> synthetic_exercises = training::cohort_exercise_ids(cohort_exercises, ties);
  std::filesystem::create_directories(out_dir);
  const std::string db_path = central ? db_option : out_dir + "/lapknot-demo.db";
  const std::filesystem::path recordings = central ? std::filesystem::path(out_dir) / "lapknot-demo.recordings" : recordings_dir(db_path);
  // A fresh demo each time: the old demo file and its recordings go. Nothing is ever deleted from a
  // PostgreSQL database (it may be a programme's): there the demo wants an empty one.
  if (!central) {
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(db_path + suffix);
  }
  std::filesystem::remove_all(recordings);

  return run_with_database_errors([&] {
    db::Database database = open_database(db_path, DatabaseUse::kCreate);
    if (const auto existing = database.list_trainees(); central && !existing.empty()) {
      throw InputError(database.path(), "trainees", "holds " + std::to_string(existing.size()) +
                                                        " trainees; the demo needs an empty PostgreSQL database or schema "
                                                        "(it deletes nothing from a shared one)");
    }
    const db::Trainee expert = database.add_trainee({"Alex Expert (demo)", "demo-cohort", std::string("demo-expert")});
    const db::Trainee novice = database.add_trainee({"Noa Novice (demo)", "demo-cohort", std::string("demo-novice")});
    std::cout << "demo: database " << db_path << ", curriculum '" << c.title << "'\n";
    // Every demo recording is signed with the installation's key, as train signs its own.
    const hw::RecordingKey key = hw::load_or_create_recording_key(training::recording_key_path(db_path));
    const std::string exercise = c.exercises.front().id;
    for (const auto& [trainee, level] : {std::pair{expert, "expert"}, std::pair{novice, "novice"}}) {
      for (int k = 0; k < repeats; ++k) {
        training::TrainOptions options;
        const std::string name = exercise + "-" + level;
        options.devices = {trajectory(name, "left"), trajectory(name, "right")};
        options.recordings_dir = recordings;
        options.recording_key = &key;
        options.exercise_id = exercise;
        std::string step = "demo: ";
        step += trainee.display_name + ": attempt " + std::to_string(k + 1) + " of " + std::to_string(repeats) + " of " + exercise;
        progress.step(step);
        const training::TrainResult r = training::train(database, c, trainee, options);
        progress.finish();
        print_attempt(trainee, k + 1, r);
      }
    }
    // The square knot, tied by instruments in the full simulation (data/curricula/instrument-ties.json,
    // tools/make_ties.py): once by each; the expert's tie is the novice's economy-of-motion reference.
    training::TrainResult expert_tie;
    for (const auto& [trainee, name] : {std::pair{expert, "tie-square"}, std::pair{novice, "tie-square-novice"}}) {
      training::TrainOptions options;
      options.devices = {trajectory(name, "left"), trajectory(name, "right")};
      options.recordings_dir = recordings;
      options.recording_key = &key;
      options.exercise_id = "tie-square-knot";
      if (trainee.id == novice.id) options.expert = &expert_tie.session.trace;
      options.on_tick = progress.session_ticks("demo: " + trainee.display_name + ": tie-square-knot", training::SessionSpec{}.max_duration);
      training::TrainResult r = training::train(database, ties, trainee, options);
      progress.finish();
      print_attempt(trainee, 1, r);
      if (trainee.id == expert.id) expert_tie = std::move(r);
    }
    if (!synthetic_exercises.empty()) train_synthetic_cohort(database, ties, synthetic_exercises, cohort_attempts, cohort_seed, recordings, key, progress);
    if (central) upload_recordings(database, records_of(database.list_attempts()));
    const std::string report_path = out_dir + "/cohort-report.html";
    std::ofstream report(report_path);
    db::write_html(db::build_cohort_report(database, "demo-cohort"), report);
    report.close();
    const std::string db_arg = central ? "'" + db_path + "'" : db_path;
    std::cout << "demo: cohort report written to " << std::filesystem::absolute(report_path).string() << "\n"
              << "demo: try `lapknot review list --db " << db_arg << "` and `lapknot progress --trainee demo-novice --db "
              << db_arg << "`\n";
    return kOk;
  });
}

const Registrar registrar({"demo", "the demo: two trainees train the first exercise and tie the square knot; a synthetic cohort learns the single throw; cohort report",
                           "usage: lapknot demo [--out DIR] [--attempts N] [--cohort-exercises IDS|all|none] [--cohort-attempts N]\n"
                           "                    [--cohort-seed N] [--db postgresql://USER@HOST[:PORT]/DBNAME] [--quiet]\n\n"
                           "Creates DIR/lapknot-demo.db (default DIR: ./demo-output), adds an expert and a novice demo\n"
                           "trainee, has each train the curriculum's first exercise N times (default 5) with scripted\n"
                           "instruments, then tie the square knot once (data/curricula/instrument-ties.json, the\n"
                           "expert's tie the novice's economy-of-motion reference). Then a synthetic cohort of four virtual\n"
                           "trainees (a fast and a slow learner, one who plateaus half way to expert, one already expert;\n"
                           "seeded by --cohort-seed, default 1) trains --cohort-exercises (default tie-single-throw; comma-\n"
                           "separated ids of instrument-ties.json, all, or none) with the tying policy, each attempt at the\n"
                           "skill of its place on the trainee's learning curve, until proficient or N attempts an exercise\n"
                           "(--cohort-attempts, 1-30, default 8), printing each learning curve. The other exercises take\n"
                           "10-25 s an attempt. Writes DIR/cohort-report.html with every trainee.\n"
                           "--db: the same demo in an empty PostgreSQL database or schema instead of DIR/lapknot-demo.db\n"
                           "(the recordings go to DIR/lapknot-demo.recordings).\n"
                           "Progress (each attempt, each second of a tie) goes to stderr; --quiet leaves it out.",
                           demo});

}  // namespace
}  // namespace lapknot::cli::demo_command
