#pragma once
// A curriculum: modules of graded exercises, each with its scene, instruments, rubric, required
// knot, proficiency rule, prerequisites and practice cap, read from JSON (docs/curriculum.md).
//
// Loading validates the whole file and collects every problem (unknown keys, wrong types, values
// out of range, missing scenes, unknown or duplicate ids, prerequisite cycles) before failing, so
// an author fixes a file in one pass. Each problem names the file, the JSON path and the line.
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lapknot/assess/attempt_metrics.hpp"
#include "lapknot/assess/rubric.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/hw/cues.hpp"
#include "lapknot/hw/guidance.hpp"

namespace lapknot::curriculum {

inline constexpr int kSchemaVersion = 1;

struct ProficiencyRule {
  int consecutive = 2;   // criteria met this many times in a row...
  int additional = 10;   // ...then this many more times (not necessarily in a row)
};

struct InstrumentSetup {
  std::string left;   // instrument in the left hand ("" if unused), e.g. "grasper"
  std::string right;  // e.g. "needle_driver"
};

// Guidance that fades (issue 31; docs/curriculum.md, "Guidance"): a reference motion per hand, the
// gains, and stages of decreasing level. A trainee starts at the first stage and moves to the next
// after `passes` passed attempts at the stage's level; the last stage has level 0 (unguided), and
// only unguided passes count towards proficiency.
// The event cues' amplitudes (hw/cues.hpp: detent_N, vibration_N, square_N, each 0-1 N) may be
// set for the whole plan (`cues`) and per stage (a stage's `cues` overrides the plan's, key by
// key); the rest of hw::CueGains keeps its defaults.
struct GuidanceStage {
  double level = 0;   // 0..1, the share of the cue
  int passes = 0;     // passed attempts at this stage that move the trainee on (0 on the last stage)
  hw::CueGains cues;  // resolved: the plan's, then the stage's own
};

struct GuidancePlan {
  std::array<std::string, 2> reference;                 // as written (left, right; "" = none)
  std::array<std::filesystem::path, 2> reference_path;  // resolved: existing files
  // "reference": "planned": both hands are guided along the virtual trainee's path for the
  // exercise's required knot (training/tying.hpp); reference and reference_path are then empty.
  bool planned = false;
  hw::GuidanceGains gains;                              // level: the stage's, set per attempt
  hw::CueGains cues;                                    // the plan's cue amplitudes (stages start from them)
  std::vector<GuidanceStage> stages;
  // The device spec that reads a hand's reference: "scripted:PATH" for a trajectory (.json),
  // "replay:PATH#left" for a recording (.lkrec); "" when the hand has none (or the plan is planned).
  std::string device_spec(int hand) const;
};

struct Exercise {
  std::string id;
  std::string title;
  std::string description;
  std::string module_id;
  std::string scene;                  // as written in the file
  std::filesystem::path scene_path;   // resolved: an existing file
  InstrumentSetup instruments;
  std::optional<KnotType> required_knot;  // none when the exercise ties no knot (also in rubric)
  assess::TaskStart task_start = assess::TaskStart::first_grasp;
  assess::TaskEnd task_end = assess::TaskEnd::knot_complete;
  assess::Rubric rubric;
  ProficiencyRule proficiency;
  std::vector<std::string> prerequisites;  // resolved: the default (previous exercise) filled in
  int practice_cap = 80;
  std::optional<GuidancePlan> guidance;    // none: the exercise is never guided
};

struct Module {
  std::string id;
  std::string title;
  std::string description;
  std::vector<std::string> exercise_ids;  // in file order
};

struct Curriculum {
  int schema_version = kSchemaVersion;
  std::string id;
  std::string title;
  std::string description;
  std::string file;          // as given to the loader
  std::string content_hash;  // of the file's bytes (content_hash.hpp)
  std::vector<Module> modules;
  std::vector<Exercise> exercises;  // all modules, in file order (the default unlock order)

  const Exercise* find(std::string_view exercise_id) const;
};

// What compute_metrics needs from an exercise: its task interval rule and required knot.
assess::MetricOptions metric_options(const Exercise& exercise, assess::MetricOptions base = {});

struct Problem {
  std::string file;
  std::string path;  // JSON path, "" for the whole document
  int line = 0;
  std::string message;
};
std::string to_string(const Problem& problem);  // "file:line: path: message"

// All problems of a curriculum file. what() lists them one per line; source() is the file and
// field() the path of the first problem.
class CurriculumError : public InputError {
 public:
  explicit CurriculumError(std::vector<Problem> problems);
  const std::vector<Problem>& problems() const { return problems_; }

 private:
  std::vector<Problem> problems_;
};

struct LoadOptions {
  // Scenes are looked up relative to the curriculum file's folder first, then in these roots.
  std::vector<std::filesystem::path> scene_search_roots;
};

struct ValidationResult {
  Curriculum curriculum;          // complete only when problems is empty
  std::vector<Problem> problems;
};

// file_label names the file in problems; base_dir is where relative scene paths start.
ValidationResult validate_curriculum_text(std::string_view text, const std::string& file_label,
                                          const std::filesystem::path& base_dir, const LoadOptions& options = {});

// Reads and validates; throws InputError if unreadable and CurriculumError listing every problem.
Curriculum load_curriculum(const std::filesystem::path& file, const LoadOptions& options = {});

// Instrument names a curriculum may use.
const std::vector<std::string>& known_instruments();

}  // namespace lapknot::curriculum
