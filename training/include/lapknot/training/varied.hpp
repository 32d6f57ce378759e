#pragma once
// The bundled expert runs played by varied hands (issue 19.7): a scripted expert tie or hand-off is
// one exact path, and a pass of it proves only that path (style.md 12). Here each expert run of
// data/experts.json is played again by seeded people (hw/variation.hpp: tempo, delay, pause, tip
// offset, tremor), and each run says what a person would meet: a physics fault, a broken thread,
// the loop stopped by its fault limit, the knot not tied. `lapknot vary` prints these as a table;
// tests/hands asserts their rates.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lapknot/common/knot_type.hpp"
#include "lapknot/hw/variation.hpp"

namespace lapknot::training {

// One entry of data/experts.json. Paths are resolved against the file's folder at load.
struct ExpertRun {
  std::string exercise;    // a curriculum exercise id
  std::string scene_path;
  std::array<std::string, 2> trajectory_paths;  // left, right (scripted trajectories)
  std::optional<KnotType> knot;  // the knot the exercise requires; none when it requires none
  double duration_s = 0;   // the script's end plus settle time
};

// Throws InputError naming the file and the field ("experts[2].duration") for bad content.
std::vector<ExpertRun> load_experts(const std::string& path);

// One run of an expert by one seeded person.
struct VariedRun {
  std::uint64_t seed = 0;
  std::array<hw::HandVariation, 2> hands;  // left, right: one person (shared tempo, delay, pause)
  std::uint64_t physics_faults = 0;
  bool breakage = false;                   // a breakage event: the thread's tension past its breaking load
  std::string stopped_because;             // "devices ended", "duration", "fault limit"
  KnotType knot_type = KnotType::kUnknot;  // the classifier's type of the final state
  bool knot_tied = false;                  // knot_type is the required knot (false when none is required)
  double wall_s = 0;

  // What a person must never meet: no fault, no broken thread, the loop not stopped by faults.
  bool clean() const { return physics_faults == 0 && !breakage && stopped_because != "fault limit"; }
};

// The session's length for a varied run: the expert's duration at the person's tempo, plus their
// delay and pause.
double varied_duration(const ExpertRun& expert, const hw::HandVariation& person);

// Plays `expert` with the hands of person `seed` (draw_variation with `ranges`, whose
// script_duration_s is set here from the trajectories). Throws InputError for bad files.
// coupled: the coupled instrument model (engine::LoopOptions::couple_instruments).
VariedRun run_varied(const ExpertRun& expert, std::uint64_t seed, const hw::VariationRanges& ranges = {},
                     bool coupled = false);

}  // namespace lapknot::training
