// `lapknot study`: the work-precision study and the stability map (issue 8; docs/study.md).
#include <filesystem>
#include <iostream>

#include "command.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/engine/study.hpp"

namespace lapknot::cli::study_command {
namespace {

namespace study = engine::study;

const char* const kUsage =
    "usage: lapknot study [--scene S ...] [--out DIR] [--quick] [--no-stability] [--no-precision] [--verbose]\n\n"
    "Runs every integrator (implicit-1/2/3: linearised backward Euler with 1-3 Newton iterations;\n"
    "semi-implicit: the paper's explicit scheme) over a range of dt on the reference scenes\n"
    "(swing, whip, knot, drape; --scene may repeat), measures the node position error against a\n"
    "fine reference, and maps stability over Young's modulus 1 MPa..10 GPa and dt 10 us..5 ms for\n"
    "120 and 1,000 nodes. Writes into DIR (default study-out):\n"
    "  study.csv, study-SCENE.svg (error against run time, log-log), study.md (tables),\n"
    "  stability.csv, stability.svg, stability.md\n"
    "--quick: the reduced CI grid (seconds). The full run takes a few minutes.";

int run_study_command(const Args& input) {
  Args args = input;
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
    if (verbose) plan.progress = &std::cerr;
    const study::StudyResult result = study::run_study(plan);
    study::write_file(dir + "study.csv", study::study_csv(result));
    study::write_file(dir + "study.md", study::study_markdown(result));
    for (const auto& s : result.scenes) study::write_file(dir + "study-" + s.scene + ".svg", study::study_svg(result, s.scene));
    std::cout << "work-precision: " << result.rows.size() << " runs on " << result.scenes.size() << " scenes -> " << dir
              << "study.{csv,md}, study-*.svg\n";
  }
  if (!no_stability) {
    study::StabilityPlan plan = quick ? study::quick_stability_plan() : study::StabilityPlan{};
    if (verbose) plan.progress = &std::cerr;
    const auto cells = study::run_stability_map(plan);
    study::write_file(dir + "stability.csv", study::stability_csv(cells));
    study::write_file(dir + "stability.svg", study::stability_svg(cells));
    study::write_file(dir + "stability.md", study::stability_markdown(cells));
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
