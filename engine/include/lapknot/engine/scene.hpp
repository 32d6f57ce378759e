#pragma once
// Scenes: a JSON description of one thread simulation (docs/scenes.md), loaded strictly, and the
// headless runner behind `lapknot simulate`.
#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapknot/physics/environment.hpp"
#include "lapknot/physics/pad_fem_definition.hpp"
#include "lapknot/physics/simulator.hpp"

namespace lapknot::engine {

using physics::Vec3;

struct Keyframe {
  double t = 0;                      // s
  Vec3 position = Vec3::Zero();      // m
  std::optional<double> torsion;     // rad
};

struct SceneControl {
  enum class Kind { Pinned, Keyframes, Force };
  int node = 0;                      // resolved (0..n-1)
  Kind kind = Kind::Pinned;
  std::vector<Keyframe> keyframes;   // Keyframes: times strictly increasing, first at t <= 0
  Vec3 force = Vec3::Zero();         // Force: N
};

struct Scene {
  std::string name;
  std::string source;                // file it came from
  physics::ThreadModel model;
  physics::ThreadState initial;
  physics::SimulatorOptions options;
  double dt = 1e-3;                  // s, one step (sub-steps inside, see SimulatorOptions)
  double duration = 1;               // s
  double output_interval = 0.01;     // s between frames
  std::vector<SceneControl> controls;
  std::string stiffness_treatment;   // "real" or what was softened (for stats)
  std::optional<physics::EnvironmentDefinition> environment;  // "environment" section, if any
  std::optional<physics::PadFemDefinition> deformable_pad;    // environment.pad.deformable (docs/pad.md)
};

// What one scene may ask for (issue 28.10; docs/scenes.md, "Limits"): the work of a run and the
// size of its result are bounded, so a scene cannot ask for hours of computing or more memory than
// the machine has. The bundled scenes use at most 165 nodes, 6e5 steps and 3e4 frames.
inline constexpr int kMaxSceneNodes = 10000;
inline constexpr long kMaxSceneSteps = 10000000;           // duration / dt
inline constexpr long kMaxSceneFrames = 100000;            // frames in the result
inline constexpr long kMaxSceneFramePoints = 10000000;     // frames x nodes (the result's size)

// Throws lapknot::InputError naming the file, the field and the allowed range.
Scene load_scene(const std::string& path);
Scene parse_scene(const nlohmann::json& document, const std::string& source);

// Control poses of a scene at time t (Catmull-Rom through keyframes, held after the last).
void controls_at(const Scene& scene, const physics::ThreadState& start, double t, std::vector<physics::ControlNode>& out);

struct Frame {
  double t = 0;
  std::vector<Vec3> points;
  std::vector<double> twist;
  std::vector<std::pair<int, Vec3>> forces;   // control node -> force on the instrument
  std::vector<physics::LinkPair> contacts;    // links in contact (for the knot tracker)
};

struct RunStats {
  long steps = 0;
  long substeps = 0;
  double wall_seconds = 0;
  std::array<double, physics::kStageCount> stage_seconds{};
  double max_strain = 0;
  double min_gap = 0;               // m, smallest distance between non-adjacent links (inf if none)
  double energy_start = 0, energy_end = 0;
  double energy_max = 0;            // J, the highest after any step of a scene with nothing driving it
  double max_tension = 0;           // N, the highest tension any link carried after a step
  int max_tension_link = -1;
  std::vector<std::string> warnings;
  bool completed = true;            // false when a numerical fault stopped the run
  // false when the result cannot be a real thread's (issue 28.4): a link carried more than the
  // material's breaking load, or a scene with nothing driving it gained energy. The warnings say
  // which, and what to change.
  bool plausible = true;
};

struct RunResult {
  std::vector<Frame> frames;
  RunStats stats;
};

// Runs the scene headless; on_frame (optional) sees each frame as it is made.
RunResult run_scene(const Scene& scene, const std::function<void(const Frame&)>& on_frame = {});

nlohmann::json to_json(const RunResult& result, const Scene& scene);

}  // namespace lapknot::engine
