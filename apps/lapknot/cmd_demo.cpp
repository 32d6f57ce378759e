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

struct DemoOptions {
  std::string out_dir;
  int repeats = 5;                 // attempts of the first exercise by each demo trainee
  std::string cohort_exercises;
  int cohort_attempts = 8;
  std::uint64_t cohort_seed = 1;
  std::string db_option;           // "" or a PostgreSQL target
  bool central = false;            // db_option is a PostgreSQL target
  bool quiet = false;
};

DemoOptions take_demo_options(Args& args) {
  DemoOptions o;
  o.out_dir = take_option(args, "--out", "demo-output");
  o.repeats = static_cast<int>(parse_number(take_option(args, "--attempts", "5"), "--attempts", 1, 50));
  o.cohort_exercises = take_option(args, "--cohort-exercises", "tie-single-throw");
  o.cohort_attempts = whole_option(take_option(args, "--cohort-attempts", "8"), "--cohort-attempts", 1, 30);
  o.cohort_seed = parse_seed_option(take_option(args, "--cohort-seed", "1"), "--cohort-seed");
  o.db_option = take_option(args, "--db");
  o.quiet = take_flag(args, "--quiet");
  o.central = db::is_postgres_target(o.db_option);
  return o;
}

void check_database_option(const DemoOptions& o) {
  if (!o.db_option.empty() && !o.central) {
    throw InputError("command line", "--db", "the demo keeps its SQLite file in --out DIR; --db takes a PostgreSQL "
                                             "target (postgresql://USER@HOST[:PORT]/DBNAME), got '" + o.db_option + "'");
  }
  if (o.central) db::check_postgres_target(o.db_option);
}

// Where the demo keeps its database and recordings.
struct DemoPlaces {
  std::string db_path;
  std::filesystem::path recordings;
};

// A fresh demo each time: the old demo file and its recordings go. Nothing is ever deleted from a
// PostgreSQL database (it may be a programme's): there the demo wants an empty one.
DemoPlaces clear_old_demo(const DemoOptions& o) {
  std::filesystem::create_directories(o.out_dir);
  DemoPlaces places;
  places.db_path = o.central ? o.db_option : o.out_dir + "/lapknot-demo.db";
  places.recordings = o.central ? std::filesystem::path(o.out_dir) / "lapknot-demo.recordings" : recordings_dir(places.db_path);
  if (!o.central) {
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(places.db_path + suffix);
  }
  std::filesystem::remove_all(places.recordings);
  return places;
}

db::Database open_demo_database(const std::string& db_path, bool central) {
  db::Database database = open_database(db_path, DatabaseUse::kCreate);
  if (const auto existing = database.list_trainees(); central && !existing.empty()) {
    throw InputError(database.path(), "trainees", "holds " + std::to_string(existing.size()) +
                                                      " trainees; the demo needs an empty PostgreSQL database or schema "
                                                      "(it deletes nothing from a shared one)");
  }
  return database;
}

// The curriculum's first exercise, `repeats` times by each trainee with its scripted trajectories.
void train_first_exercise(db::Database& database, const curriculum::Curriculum& c, const db::Trainee& expert,
                          const db::Trainee& novice, int repeats, const std::filesystem::path& recordings,
                          const hw::RecordingKey& key, Progress& progress) {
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
}

// The square knot, tied by instruments in the full simulation (data/curricula/instrument-ties.json,
// tools/make_ties.py): once by each; the expert's tie is the novice's economy-of-motion reference.
void tie_square_knots(db::Database& database, const curriculum::Curriculum& ties, const db::Trainee& expert,
                      const db::Trainee& novice, const std::filesystem::path& recordings, const hw::RecordingKey& key,
                      Progress& progress) {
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
}

void write_demo_report(db::Database& database, const std::string& out_dir, const std::string& db_path, bool central) {
  const std::string report_path = out_dir + "/cohort-report.html";
  std::ofstream report(report_path);
  db::write_html(db::build_cohort_report(database, "demo-cohort"), report);
  report.close();
  const std::string db_arg = central ? "'" + db_path + "'" : db_path;
  std::cout << "demo: cohort report written to " << std::filesystem::absolute(report_path).string() << "\n"
            << "demo: try `lapknot review list --db " << db_arg << "` and `lapknot progress --trainee demo-novice --db "
            << db_arg << "`\n";
}

int demo(const Args& input) {
  Args args = input;
  const DemoOptions o = take_demo_options(args);
  Progress progress(o.quiet);
  expect_positionals(args, 0, "no positional arguments");
  check_database_option(o);
  // Every input is checked before the old demo goes.
  const curriculum::Curriculum c = curriculum::load_curriculum(default_curriculum());
  const curriculum::Curriculum ties = curriculum::load_curriculum(std::string(LAPKNOT_SOURCE_DIR) + "/data/curricula/instrument-ties.json");
  const std::vector<std::string> synthetic_exercises = training::cohort_exercise_ids(o.cohort_exercises, ties);
  const DemoPlaces places = clear_old_demo(o);

  return run_with_database_errors([&] {
    db::Database database = open_demo_database(places.db_path, o.central);
    const db::Trainee expert = database.add_trainee({"Alex Expert (demo)", "demo-cohort", std::string("demo-expert")});
    const db::Trainee novice = database.add_trainee({"Noa Novice (demo)", "demo-cohort", std::string("demo-novice")});
    std::cout << "demo: database " << places.db_path << ", curriculum '" << c.title << "'\n";
    // Every demo recording is signed with the installation's key, as train signs its own.
    const hw::RecordingKey key = hw::load_or_create_recording_key(training::recording_key_path(places.db_path));
    train_first_exercise(database, c, expert, novice, o.repeats, places.recordings, key, progress);
    tie_square_knots(database, ties, expert, novice, places.recordings, key, progress);
    if (!synthetic_exercises.empty()) {
      train_synthetic_cohort(database, ties, synthetic_exercises, o.cohort_attempts, o.cohort_seed, places.recordings, key, progress);
    }
    if (o.central) upload_recordings(database, records_of(database.list_attempts()));
    write_demo_report(database, o.out_dir, places.db_path, o.central);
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
