// lapknot demo: the README's main command. Runs the bundled overhand-knot scene headless and
// writes its frames (the full demo with trainees, curriculum and report builds on this).
#include <filesystem>
#include <fstream>
#include <iostream>

#include "command.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/engine/scene.hpp"

namespace lapknot::cli {
namespace {

int demo(const Args& input) {
  Args args = input;
  const std::string out_dir = take_option(args, "--out", "demo-output");
  expect_positionals(args, 0, "no positional arguments");
  std::filesystem::create_directories(out_dir);
  const std::string scene_path = std::string(LAPKNOT_SOURCE_DIR) + "/data/scenes/overhand-tighten.json";
  const engine::Scene scene = engine::load_scene(scene_path);
  std::cout << "demo: " << scene.name << " (" << scene.model.node_count << " nodes, real 3-0 nylon, "
            << physics::to_string(scene.options.integrator) << " at dt = " << scene.dt * 1e3 << " ms)\n";
  const engine::RunResult result = engine::run_scene(scene);
  const std::string out = out_dir + "/overhand-tighten.result.json";
  std::ofstream(out) << engine::to_json(result, scene).dump() << "\n";
  const auto& s = result.stats;
  std::cout << "demo: simulated " << scene.duration << " s in " << s.wall_seconds << " s wall (" << s.substeps
            << " sub-steps), max strain " << s.max_strain << ", min gap " << s.min_gap * 1e3 << " mm\n"
            << "demo: frames written to " << out << "\n";
  return s.completed ? kOk : kFailed;
}

const Registrar registrar({"demo", "run the demo (bundled scene, scripted instruments)",
                           "usage: lapknot demo [--out DIR]\n\nRuns the bundled demo and writes its output to DIR "
                           "(default ./demo-output).",
                           demo});

}  // namespace
}  // namespace lapknot::cli
