// `lapknot study`: the work-precision study and the stability map (issue 8; docs/study.md).
#include <filesystem>
#include <iostream>

#include "command.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/study/study.hpp"
#include "lapknot/training/validity.hpp"
#include "db_cli.hpp"
#include "parallel.hpp"
#include "progress.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::study_command {
namespace {

const char* const kUsage =
    "usage: lapknot study [--scene S ...] [--out DIR] [--quick] [--no-stability] [--no-precision] [--verbose] [--quiet]\n\n"
    "Runs every integrator (implicit-1/2/3: linearised backward Euler with 1-3 Newton iterations;\n"
    "semi-implicit: the paper's explicit scheme) over a range of dt on the reference scenes\n"
    "(swing, whip, knot, drape; --scene may repeat), measures the node position error against a\n"
    "fine reference, and maps stability over Young's modulus 1 MPa..10 GPa and dt 10 us..5 ms for\n"
    "120 and 1,000 nodes. Writes into DIR (default study-out):\n"
    "  study.csv, study-SCENE.svg (error against run time, log-log), study.md (tables),\n"
    "  stability.csv, stability.svg, stability.md\n"
    "--quick: the reduced CI grid (seconds). The full run takes a few minutes.\n"
    "Each run is a progress line on stderr (rewritten in place on a terminal; --verbose: a line each\n"
    "even there); --quiet leaves them out.\n\n"
    "usage: lapknot study validity [--exercise ID] [--curriculum FILE] [--trainees N] [--first-seed S] [--jobs J]\n"
    "                              [--out FILE] [--quiet]\n\n"
    "The virtual trainee's expert, intermediate and novice profiles (N seeds each, default 20, from S,\n"
    "default 1: a rubric set on seeds 1-20 is checked on others with --first-seed 101) tie the\n"
    "exercise (default tie-single-throw of --curriculum, default data/curricula/instrument-ties.json); prints each profile's pass rate and, per\n"
    "metric and for the score, expert against novice: the means, Cohen's d and the ROC AUC.";

// `lapknot study validity`: the synthetic cohort's expert, intermediate and novice attempts at one
// exercise, and how well the scores separate them (training/validity.hpp; docs/validity.md).
int run_validity(Args args) {
  args.erase(args.begin());
  // The instrument ties by default: the exercises the virtual trainee ties.
  const curriculum::Curriculum c = curriculum::load_curriculum(
      take_option(args, "--curriculum", std::string(LAPKNOT_SOURCE_DIR) + "/data/curricula/instrument-ties.json"));
  const std::string exercise_id = take_option(args, "--exercise", "tie-single-throw");
  const int trainees = static_cast<int>(parse_number(take_option(args, "--trainees", "20"), "--trainees", 2, 1000));
  const int threads = static_cast<int>(parse_number(take_option(args, "--jobs", "1"), "--jobs", 1, 256));
  const auto first_seed = static_cast<std::uint64_t>(parse_number(take_option(args, "--first-seed", "1"), "--first-seed", 1, 1e9));
  const std::string out = take_option(args, "--out");
  Progress progress(take_flag(args, "--quiet"));
  expect_positionals(args, 0, "no positional arguments after validity");
  const curriculum::Exercise& exercise = exercise_option(c, exercise_id);
  const std::vector<std::string> profiles = {"expert", "intermediate", "novice"};
  const std::size_t count = profiles.size() * static_cast<std::size_t>(trainees);
  const auto attempts = run_in_order<training::ValidityAttempt>(
      count, threads,
      [&](std::size_t k) {
        return training::validity_attempt(exercise, profiles[k / static_cast<std::size_t>(trainees)],
                                          first_seed + k % static_cast<std::size_t>(trainees));
      },
      [&](std::size_t k, const training::ValidityAttempt& a) {
        char text[160];
        std::snprintf(text, sizeof text, "validity: %zu of %zu: %s seed %llu: %.1f%s", k + 1, count, a.profile.c_str(),
                      static_cast<unsigned long long>(a.seed), a.score, a.passed ? " passed" : "");
        progress.step(text);
      });
  progress.finish();
  const std::string text = "# Validity: " + exercise.id + ", " + std::to_string(trainees) + " virtual trainees a profile\n\n" +
                           training::validity_markdown(training::summarise_validity(exercise.id, attempts));
  if (out.empty()) {
    std::cout << text;
  } else {
    study::write_file(out, text);
    std::cout << "validity: " << count << " attempts -> " << out << "\n";
  }
  return kOk;
}

int run_study_command(const Args& input) {
  Args args = input;
  if (!args.empty() && args[0] == "validity") return run_validity(args);
  if (wants_help(args)) {
    std::cout << kUsage << "\n";
    return kOk;
  }
  std::vector<std::string> scenes;
  for (std::string s = take_option(args, "--scene"); !s.empty(); s = take_option(args, "--scene")) scenes.push_back(s);
  const std::string out = take_option(args, "--out", "study-out");
  const bool quick = take_flag(args, "--quick");
  const bool no_stability = take_flag(args, "--no-stability");
  const bool no_precision = take_flag(args, "--no-precision");
  const bool verbose = take_flag(args, "--verbose");
  Progress progress(take_flag(args, "--quiet"));
  // --verbose: every step on its own line, even on a terminal.
  std::ostream& steps = verbose ? std::cerr : progress.stream();
  expect_positionals(args, 0, "no positional arguments");
  const auto known = study::reference_scenes();
  for (const std::string& s : scenes) study::find_scene(known, s);  // InputError for an unknown name

  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) throw InputError(out, "--out", "cannot create the output directory: " + ec.message());
  const std::string dir = out + "/";

  if (!no_precision) {
    study::StudyPlan plan = quick ? study::quick_plan() : study::StudyPlan{};
    if (!scenes.empty()) plan.scenes = scenes;
    plan.progress = &steps;
    const study::StudyResult result = study::run_study(plan);
    study::write_file(dir + "study.csv", study::study_csv(result));
    study::write_file(dir + "study.md", study::study_markdown(result));
    for (const auto& s : result.scenes) study::write_file(dir + "study-" + s.scene + ".svg", study::study_svg(result, s.scene));
    progress.finish();
    std::cout << "work-precision: " << result.rows.size() << " runs on " << result.scenes.size() << " scenes -> " << dir
              << "study.{csv,md}, study-*.svg\n";
  }
  if (!no_stability) {
    study::StabilityPlan plan = quick ? study::quick_stability_plan() : study::StabilityPlan{};
    plan.progress = &steps;
    const auto cells = study::run_stability_map(plan);
    study::write_file(dir + "stability.csv", study::stability_csv(cells));
    study::write_file(dir + "stability.svg", study::stability_svg(cells));
    study::write_file(dir + "stability.md", study::stability_markdown(cells));
    progress.finish();
    long stable = 0;
    for (const auto& c : cells) stable += c.stable ? 1 : 0;
    std::cout << "stability: " << cells.size() << " cells, " << stable << " stable -> " << dir << "stability.{csv,svg,md}\n";
  }
  return kOk;
}

const Registrar registrar({"study", "work-precision study and stability map of the integrators (docs/study.md)", kUsage,
                           run_study_command});

}  // namespace
}  // namespace lapknot::cli::study_command
