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
#include "lapknot/db/report.hpp"
#include "lapknot/training/attempt.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::demo_command {
namespace {

std::string trajectory(const std::string& name, const char* side) {
  return "scripted:" + std::string(LAPKNOT_SOURCE_DIR) + "/data/trajectories/" + name + "-" + side + ".json";
}

void print_attempt(const db::Trainee& trainee, int k, const training::TrainResult& r) {
  std::printf("demo: %-20s attempt %d of %s: score %5.1f %s", trainee.display_name.c_str(), k, r.exercise_id.c_str(),
              r.assessment.score.score, r.assessment.score.passed ? "passed" : "not passed");
  if (r.knot_type != "unknot" && !r.knot_type.empty()) std::printf(", %s tied", r.knot_type.c_str());
  if (const auto economy = r.assessment.metrics.value("economy.path_length"); economy && std::isfinite(*economy)) {
    std::printf(", path %.2f times the expert's", *economy);
  }
  for (const auto& reason : r.assessment.score.reasons) std::printf("; %s", reason.c_str());
  for (const auto& u : r.unlocked) std::printf("; unlocked %s", u.c_str());
  std::printf("\n");
}

int demo(const Args& input) {
  Args args = input;
  const std::string out_dir = take_option(args, "--out", "demo-output");
  const int repeats = static_cast<int>(parse_number(take_option(args, "--attempts", "5"), "--attempts", 1, 50));
  expect_positionals(args, 0, "no positional arguments");
  std::filesystem::create_directories(out_dir);
  const std::string db_path = out_dir + "/lapknot-demo.db";
  // A fresh demo each time: the old demo database and its recordings go.
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(db_path + suffix);
  std::filesystem::remove_all(recordings_dir(db_path));

  const curriculum::Curriculum c = curriculum::load_curriculum(default_curriculum());
  return run_with_database_errors([&] {
    db::Database database = open_database(db_path, DatabaseUse::kCreate);
    const db::Trainee expert = database.add_trainee({"Alex Expert (demo)", "demo-cohort", std::string("demo-expert")});
    const db::Trainee novice = database.add_trainee({"Noa Novice (demo)", "demo-cohort", std::string("demo-novice")});
    std::cout << "demo: database " << db_path << ", curriculum '" << c.title << "'\n";
    const std::string exercise = c.exercises.front().id;
    for (const auto& [trainee, level] : {std::pair{expert, "expert"}, std::pair{novice, "novice"}}) {
      for (int k = 0; k < repeats; ++k) {
        training::TrainOptions options;
        const std::string name = exercise + "-" + level;
        options.devices = {trajectory(name, "left"), trajectory(name, "right")};
        options.recordings_dir = recordings_dir(db_path);
        options.exercise_id = exercise;
        print_attempt(trainee, k + 1, training::train(database, c, trainee, options));
      }
    }
    // The square knot, tied by instruments in the full simulation (data/curricula/instrument-ties.json,
    // tools/make_ties.py): once by each; the expert's tie is the novice's economy-of-motion reference.
    const curriculum::Curriculum ties = curriculum::load_curriculum(std::string(LAPKNOT_SOURCE_DIR) + "/data/curricula/instrument-ties.json");
    training::TrainResult expert_tie;
    for (const auto& [trainee, name] : {std::pair{expert, "tie-square"}, std::pair{novice, "tie-square-novice"}}) {
      training::TrainOptions options;
      options.devices = {trajectory(name, "left"), trajectory(name, "right")};
      options.recordings_dir = recordings_dir(db_path);
      options.exercise_id = "tie-square-knot";
      if (trainee.id == novice.id) options.expert = &expert_tie.session.trace;
      training::TrainResult r = training::train(database, ties, trainee, options);
      print_attempt(trainee, 1, r);
      if (trainee.id == expert.id) expert_tie = std::move(r);
    }
    const std::string report_path = out_dir + "/cohort-report.html";
    std::ofstream report(report_path);
    db::write_html(db::build_cohort_report(database, "demo-cohort"), report);
    report.close();
    std::cout << "demo: cohort report written to " << std::filesystem::absolute(report_path).string() << "\n"
              << "demo: try `lapknot review list --db " << db_path << "` and `lapknot progress --trainee demo-novice --db "
              << db_path << "`\n";
    return kOk;
  });
}

const Registrar registrar({"demo", "the demo: two trainees train the first exercise and tie the square knot; cohort report",
                           "usage: lapknot demo [--out DIR] [--attempts N]\n\n"
                           "Creates DIR/lapknot-demo.db (default DIR: ./demo-output), adds an expert and a novice demo\n"
                           "trainee, has each train the curriculum's first exercise N times (default 5) with scripted\n"
                           "instruments, then tie the square knot once (data/curricula/instrument-ties.json, the\n"
                           "expert's tie the novice's economy-of-motion reference), and writes DIR/cohort-report.html.",
                           demo});

}  // namespace
}  // namespace lapknot::cli::demo_command
