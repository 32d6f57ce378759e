// `lapknot progress --trainee ID`: where a trainee stands in each exercise.
#include <cstdio>
#include <iostream>
#include <map>

#include "command.hpp"
#include "db_cli.hpp"

namespace lapknot::cli::progress_command {
namespace {

const std::string kHelp = std::string(
                              "usage: lapknot progress --trainee ID [--db PATH]\n\n"
                              "Shows, per exercise, the status (locked, open, proficient), attempts, passes\n"
                              "(in a row and in total), attempts to proficiency, and best and latest scores\n"
                              "(effective scores: an instructor's override, else the latest rescore).\n\n"
                              "options:\n"
                              "  --trainee ID  trainee number or your own id (see `lapknot trainee list`)\n") +
                          kDbOptionHelp;

int show_progress(const Args& all) {
  if (wants_help(all)) {
    std::cout << kHelp << "\n";
    return kOk;
  }
  Args args = all;
  const std::string path = take_database_path(args);
  const std::string reference = take_option(args, "--trainee");
  expect_positionals(args, 0, "no positional arguments");
  if (reference.empty()) throw InputError("command line", "--trainee", "is required; see `lapknot trainee list`");
  auto database = open_database(path, DatabaseUse::kRead);
  const auto trainee = resolve_trainee(database, reference);
  const auto progress = database.list_progress(trainee.id);

  std::cout << "trainee " << trainee.id << ": " << trainee.display_name << " (cohort " << trainee.cohort << ")\n";
  if (progress.empty()) {
    std::cout << "no progress yet; run `lapknot train --trainee " << trainee.id << "`\n";
    return kOk;
  }
  struct Scores {
    double best = -1.0;
    double latest = -1.0;
  };
  std::map<std::string, Scores> scores;
  for (const auto& attempt : database.list_attempts({trainee.id, std::nullopt, std::nullopt})) {
    auto& s = scores[attempt.record.exercise_id];
    s.best = std::max(s.best, attempt.effective_score());
    s.latest = attempt.effective_score();  // listed in attempt order
  }
  const auto score_text = [](double score) {
    char text[16];
    if (score < 0) return std::string("-");
    std::snprintf(text, sizeof text, "%.1f", score);
    return std::string(text);
  };
  std::printf("%-28s %-11s %8s %7s %8s %13s %6s %6s\n", "exercise", "status", "attempts", "passes", "in a row",
              "to proficient", "best", "latest");
  for (const auto& p : progress) {
    const auto& s = scores[p.exercise_id];
    std::printf("%-28s %-11s %8d %7d %8d %13s %6s %6s\n", p.exercise_id.c_str(), db::to_string(p.status), p.attempts,
                p.total_passes, p.consecutive_passes,
                p.attempts_to_proficiency ? std::to_string(*p.attempts_to_proficiency).c_str() : "-",
                score_text(s.best).c_str(), score_text(s.latest).c_str());
  }
  return kOk;
}

int run(const Args& all) {
  return run_with_database_errors([&] { return show_progress(all); });
}

}  // namespace

static Registrar progress_command({"progress", "a trainee's status per exercise", kHelp, run});

}  // namespace lapknot::cli::progress_command
