// Curriculum loading in three passes over the parsed document: (1) shape, types and ranges of
// every field, building the Curriculum as we go; (2) references between exercises (ids exist, no
// duplicates) and to scene files; (3) prerequisite cycles. Every pass appends to one problem list
// instead of throwing, so the author sees all problems at once. Lines come from JsonLineIndex.
#include "lapknot/curriculum/curriculum.hpp"

#include <algorithm>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "lapknot/common/content_hash.hpp"
#include "lapknot/common/json_text.hpp"
#include "lapknot/curriculum/json_lines.hpp"

namespace lapknot::curriculum {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string join(const std::vector<std::string>& items, const char* separator = ", ") {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? separator : "") + items[i];
  return out;
}

const char* type_name(const json& value) {
  switch (value.type()) {
    case json::value_t::null: return "null";
    case json::value_t::object: return "an object";
    case json::value_t::array: return "an array";
    case json::value_t::string: return "a string";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "an integer";
    case json::value_t::number_float: return "a number with a fraction";
    default: return "something else";
  }
}

std::string number_text(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

class Validator {
 public:
  Validator(std::string_view text, std::string file, fs::path base_dir, const LoadOptions& options)
      : text_(text), file_(std::move(file)), base_dir_(std::move(base_dir)), options_(options), lines_(text) {}

  ValidationResult run() {
    ValidationResult result;
    result.curriculum.file = file_;
    result.curriculum.content_hash = content_hash(text_);
    json doc;
    try {
      doc = parse_json_text(text_, file_);
    } catch (const JsonTextError& e) {
      const std::string& path = e.json_path();
      problems_.push_back({file_, path, path.empty() ? e.line() : lines_.line_of(path), e.detail()});
      result.problems = std::move(problems_);
      return result;
    }
    for (const auto& duplicate : lines_.duplicate_keys())
      problems_.push_back({file_, duplicate.path, duplicate.line,
                           "duplicate key (first at line " + std::to_string(duplicate.first_line) + ")"});
    read_root(doc, result.curriculum);
    check_references(result.curriculum);
    result.problems = std::move(problems_);
    return result;
  }

 private:
  void problem(const std::string& path, std::string message) {
    problems_.push_back({file_, path, lines_.line_of(path), std::move(message)});
  }

  void check_keys(const json& object, const std::string& path, std::initializer_list<const char*> allowed) {
    for (const auto& [key, value] : object.items()) {
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; })) {
        std::vector<std::string> names(allowed.begin(), allowed.end());
        problem(child_path(path, key), "unknown key (allowed: " + join(names) + ")");
      }
    }
  }

  // The member if present; reports a missing required member at the object's path.
  const json* member(const json& object, const std::string& path, const char* key, bool required) {
    auto it = object.find(key);
    if (it == object.end()) {
      if (required) problem(child_path(path, key), "required key missing");
      return nullptr;
    }
    return &*it;
  }

  bool expect(const json& value, const std::string& path, bool ok, const char* wanted) {
    if (!ok) problem(path, std::string("expected ") + wanted + ", found " + type_name(value));
    return ok;
  }

  std::optional<std::string> get_string(const json& object, const std::string& path, const char* key, bool required) {
    const json* value = member(object, path, key, required);
    if (!value) return std::nullopt;
    const std::string at = child_path(path, key);
    if (!expect(*value, at, value->is_string(), "a string")) return std::nullopt;
    std::string text = value->get<std::string>();
    if (text.empty()) {
      problem(at, "must not be empty");
      return std::nullopt;
    }
    return text;
  }

  std::optional<int> get_int(const json& object, const std::string& path, const char* key, bool required, int min,
                             int max) {
    const json* value = member(object, path, key, required);
    if (!value) return std::nullopt;
    const std::string at = child_path(path, key);
    if (!expect(*value, at, value->is_number_integer(), "an integer")) return std::nullopt;
    const std::int64_t v = value->get<std::int64_t>();
    if (v < min || v > max) {
      problem(at, "must be between " + std::to_string(min) + " and " + std::to_string(max) + ", found " +
                      std::to_string(v));
      return std::nullopt;
    }
    return static_cast<int>(v);
  }

  // min_exclusive: the value must be > min (else >= min).
  std::optional<double> get_number(const json& object, const std::string& path, const char* key, bool required,
                                   double min, bool min_exclusive, double max) {
    const json* value = member(object, path, key, required);
    if (!value) return std::nullopt;
    const std::string at = child_path(path, key);
    if (!expect(*value, at, value->is_number(), "a number")) return std::nullopt;
    const double v = value->get<double>();
    const bool low = min_exclusive ? !(v > min) : !(v >= min);
    if (low || !(v <= max)) {
      problem(at, std::string("must be ") + (min_exclusive ? "> " : ">= ") + number_text(min) + " and <= " +
                      number_text(max) + ", found " + number_text(v));
      return std::nullopt;
    }
    return v;
  }

  const json* get_array(const json& object, const std::string& path, const char* key, bool required) {
    const json* value = member(object, path, key, required);
    if (!value) return nullptr;
    if (!expect(*value, child_path(path, key), value->is_array(), "an array")) return nullptr;
    return value;
  }

  const json* get_object(const json& object, const std::string& path, const char* key, bool required) {
    const json* value = member(object, path, key, required);
    if (!value) return nullptr;
    if (!expect(*value, child_path(path, key), value->is_object(), "an object")) return nullptr;
    return value;
  }

  std::optional<std::string> get_metric(const json& object, const std::string& path, const char* key, bool required) {
    auto name = get_string(object, path, key, required);
    if (name && !assess::is_known_metric(*name)) {
      problem(child_path(path, key), "unknown metric '" + *name + "' (see docs/metrics.md)");
      return std::nullopt;
    }
    return name;
  }

  void read_root(const json& doc, Curriculum& curriculum) {
    if (!expect(doc, "", doc.is_object(), "an object at the top level")) return;
    check_keys(doc, "", {"schema_version", "id", "title", "description", "modules"});
    if (auto v = get_int(doc, "", "schema_version", true, kSchemaVersion, kSchemaVersion))
      curriculum.schema_version = *v;
    curriculum.id = get_string(doc, "", "id", true).value_or("");
    curriculum.title = get_string(doc, "", "title", true).value_or("");
    curriculum.description = get_string(doc, "", "description", false).value_or("");
    const json* modules = get_array(doc, "", "modules", true);
    if (!modules) return;
    if (modules->empty()) problem("modules", "must list at least one module");
    for (std::size_t m = 0; m < modules->size(); ++m) read_module((*modules)[m], element_path("modules", m), curriculum);
  }

  void read_module(const json& value, const std::string& path, Curriculum& curriculum) {
    if (!expect(value, path, value.is_object(), "an object")) return;
    check_keys(value, path, {"id", "title", "description", "exercises"});
    Module module;
    module.id = get_string(value, path, "id", true).value_or("");
    module.title = get_string(value, path, "title", true).value_or("");
    module.description = get_string(value, path, "description", false).value_or("");
    if (const json* exercises = get_array(value, path, "exercises", true)) {
      if (exercises->empty()) problem(child_path(path, "exercises"), "must list at least one exercise");
      for (std::size_t e = 0; e < exercises->size(); ++e) {
        const std::string at = element_path(child_path(path, "exercises"), e);
        Exercise exercise;
        exercise.module_id = module.id;
        if (read_exercise((*exercises)[e], at, exercise)) {
          module.exercise_ids.push_back(exercise.id);
          exercise_paths_.push_back(at);
          curriculum.exercises.push_back(std::move(exercise));
        }
      }
    }
    module_paths_.push_back(path);
    curriculum.modules.push_back(std::move(module));
  }

  // Returns false only when the exercise is too broken to refer to (not an object).
  bool read_exercise(const json& value, const std::string& path, Exercise& exercise) {
    if (!expect(value, path, value.is_object(), "an object")) return false;
    check_keys(value, path,
               {"id", "title", "description", "scene", "instruments", "required_knot", "task", "rubric",
                "proficiency", "prerequisites", "practice_cap", "guidance"});
    exercise.id = get_string(value, path, "id", true).value_or("");
    exercise.title = get_string(value, path, "title", true).value_or("");
    exercise.description = get_string(value, path, "description", false).value_or("");
    exercise.scene = get_string(value, path, "scene", true).value_or("");

    if (const json* instruments = get_object(value, path, "instruments", true)) {
      const std::string at = child_path(path, "instruments");
      check_keys(*instruments, at, {"left", "right"});
      exercise.instruments.left = get_string(*instruments, at, "left", false).value_or("");
      exercise.instruments.right = get_string(*instruments, at, "right", false).value_or("");
      for (const char* side : {"left", "right"}) {
        const std::string& name = side[0] == 'l' ? exercise.instruments.left : exercise.instruments.right;
        const auto& known = known_instruments();
        if (!name.empty() && std::find(known.begin(), known.end(), name) == known.end())
          problem(child_path(at, side), "unknown instrument '" + name + "' (allowed: " + join(known) + ")");
      }
      if (!instruments->contains("left") && !instruments->contains("right"))
        problem(at, "needs at least one of left, right");
    }

    if (const json* knot = member(value, path, "required_knot", false); knot && !knot->is_null()) {
      if (auto name = get_string(value, path, "required_knot", false)) {
        // The knots a person can be asked to tie, spelt as the classifier names them (common/knot_type.hpp).
        std::string refusal;
        exercise.required_knot = find_knot_type(*name, kNamedKnots, &refusal);
        if (!exercise.required_knot) problem(child_path(path, "required_knot"), refusal);
      }
    }

    if (const json* task = get_object(value, path, "task", false)) read_task(*task, child_path(path, "task"), exercise);

    if (const json* rubric = get_object(value, path, "rubric", true))
      read_rubric(*rubric, child_path(path, "rubric"), exercise.rubric);
    exercise.rubric.required_knot = exercise.required_knot;

    if (const json* rule = get_object(value, path, "proficiency", true)) {
      const std::string at = child_path(path, "proficiency");
      check_keys(*rule, at, {"consecutive", "additional"});
      exercise.proficiency.consecutive = get_int(*rule, at, "consecutive", true, 1, 1000).value_or(1);
      exercise.proficiency.additional = get_int(*rule, at, "additional", true, 0, 1000).value_or(0);
    }
    if (auto cap = get_int(value, path, "practice_cap", true, 1, 10000)) {
      exercise.practice_cap = *cap;
      const int needed = exercise.proficiency.consecutive + exercise.proficiency.additional;
      if (*cap < needed)
        problem(child_path(path, "practice_cap"), "must be at least consecutive + additional = " +
                                                      std::to_string(needed) + ", found " + std::to_string(*cap));
    }

    if (const json* guidance = get_object(value, path, "guidance", false)) {
      exercise.guidance = read_guidance(*guidance, child_path(path, "guidance"));
      if (exercise.guidance->planned && !exercise.required_knot) {
        problem(child_path(child_path(path, "guidance"), "reference"), "\"planned\" follows the virtual trainee's plan for the required knot: the exercise has no required_knot");
      }
    }

    if (const json* prerequisites = get_array(value, path, "prerequisites", false)) {
      explicit_prerequisites_.insert(path);
      const std::string at = child_path(path, "prerequisites");
      for (std::size_t i = 0; i < prerequisites->size(); ++i) {
        const json& item = (*prerequisites)[i];
        if (!expect(item, element_path(at, i), item.is_string(), "a string (an exercise id)")) continue;
        exercise.prerequisites.push_back(item.get<std::string>());
      }
    }
    return true;
  }

  GuidancePlan read_guidance(const json& guidance, const std::string& path) {
    GuidancePlan plan;
    check_keys(guidance, path, {"reference", "mode", "stiffness_N_per_m", "damping_Ns_per_m", "max_force_N", "look_ahead_s", "cues", "stages"});
    const json* reference_value = member(guidance, path, "reference", true);
    if (reference_value && reference_value->is_string()) {
      plan.planned = reference_value->get<std::string>() == "planned";
      if (!plan.planned) {
        problem(child_path(path, "reference"), "'" + reference_value->get<std::string>() +
                                                   "': a reference is an object {left, right} of files, or \"planned\" (the virtual trainee's path)");
      }
    } else if (const json* reference = get_object(guidance, path, "reference", false)) {
      const std::string at = child_path(path, "reference");
      check_keys(*reference, at, {"left", "right"});
      for (int hand = 0; hand < 2; ++hand) {
        const char* side = hand == 0 ? "left" : "right";
        plan.reference[hand] = get_string(*reference, at, side, false).value_or("");
        if (plan.reference[hand].empty()) continue;
        const fs::path file(plan.reference[hand]);
        if (file.extension() != ".json" && file.extension() != ".lkrec") {
          problem(child_path(at, side), "'" + plan.reference[hand] + "' is neither a trajectory (.json) nor a recording (.lkrec)");
        } else if (auto resolved = resolve_scene(plan.reference[hand])) {
          plan.reference_path[hand] = *resolved;
        } else {
          problem(child_path(at, side), "reference file '" + plan.reference[hand] + "' not found");
        }
      }
      if (plan.reference[0].empty() && plan.reference[1].empty()) problem(at, "needs at least one of left, right");
    }
    if (auto mode = get_string(guidance, path, "mode", false)) {
      if (auto parsed = hw::guidance_mode_from_string(*mode)) plan.gains.mode = *parsed;
      else problem(child_path(path, "mode"), "unknown mode '" + *mode + "' (allowed: time_indexed, nearest_ahead)");
    }
    hw::GuidanceGains& g = plan.gains;
    g.stiffness_N_per_m = get_number(guidance, path, "stiffness_N_per_m", false, 0, false, hw::kGuidanceMaxStiffnessNPerM).value_or(g.stiffness_N_per_m);
    g.damping_Ns_per_m = get_number(guidance, path, "damping_Ns_per_m", false, 0, false, hw::kGuidanceMaxDampingNsPerM).value_or(g.damping_Ns_per_m);
    g.max_force_N = get_number(guidance, path, "max_force_N", false, 0, false, hw::kGuidanceMaxForceN).value_or(g.max_force_N);
    g.look_ahead_s = get_number(guidance, path, "look_ahead_s", false, hw::kGuidanceMinLookAheadS, false, hw::kGuidanceMaxLookAheadS).value_or(g.look_ahead_s);
    read_cues(guidance, path, plan.cues);
    if (const json* stages = get_array(guidance, path, "stages", true)) {
      const std::string at = child_path(path, "stages");
      if (stages->size() < 2) problem(at, "needs at least two stages (a guided one, then the unguided last)");
      for (std::size_t i = 0; i < stages->size(); ++i) {
        const json& item = (*stages)[i];
        const std::string item_path = element_path(at, i);
        if (!expect(item, item_path, item.is_object(), "an object")) continue;
        check_keys(item, item_path, {"level", "passes", "cues"});
        GuidanceStage stage;
        stage.cues = plan.cues;
        read_cues(item, item_path, stage.cues);
        stage.level = get_number(item, item_path, "level", true, 0, false, 1).value_or(0);
        const bool last = i + 1 == stages->size();
        if (last) {
          if (item.contains("passes")) problem(child_path(item_path, "passes"), "the last stage has no passes: it is where proficiency is earned");
          if (stage.level != 0) problem(child_path(item_path, "level"), "the last stage must be unguided (level 0), found " + number_text(stage.level));
        } else {
          stage.passes = get_int(item, item_path, "passes", true, 1, 1000).value_or(1);
          if (stage.level <= 0) problem(child_path(item_path, "level"), "a stage before the last must guide (level > 0)");
        }
        if (!plan.stages.empty() && stage.level > plan.stages.back().level) {
          problem(child_path(item_path, "level"), "guidance must fade: " + number_text(stage.level) + " is above the stage before (" +
                                                      number_text(plan.stages.back().level) + ")");
        }
        plan.stages.push_back(stage);
      }
    }
    return plan;
  }

  // `cues` of a guidance plan or stage: the event cues' amplitudes, each within hw::validate_cue_gains's range.
  void read_cues(const json& owner, const std::string& owner_path, hw::CueGains& cues) {
    const json* object = get_object(owner, owner_path, "cues", false);
    if (!object) return;
    const std::string path = child_path(owner_path, "cues");
    check_keys(*object, path, {"detent_N", "vibration_N", "square_N"});
    cues.detent_N = get_number(*object, path, "detent_N", false, 0, false, hw::kCueMaxAmplitudeN).value_or(cues.detent_N);
    cues.vibration_N = get_number(*object, path, "vibration_N", false, 0, false, hw::kCueMaxAmplitudeN).value_or(cues.vibration_N);
    cues.square_N = get_number(*object, path, "square_N", false, 0, false, hw::kCueMaxAmplitudeN).value_or(cues.square_N);
  }

  void read_task(const json& task, const std::string& path, Exercise& exercise) {
    check_keys(task, path, {"start", "end"});
    if (auto start = get_string(task, path, "start", false)) {
      if (*start == "first_grasp") exercise.task_start = assess::TaskStart::first_grasp;
      else if (*start == "first_sample") exercise.task_start = assess::TaskStart::first_sample;
      else problem(child_path(path, "start"), "must be first_grasp or first_sample, found '" + *start + "'");
    }
    if (auto end = get_string(task, path, "end", false)) {
      if (*end == "knot_complete") exercise.task_end = assess::TaskEnd::knot_complete;
      else if (*end == "last_event") exercise.task_end = assess::TaskEnd::last_event;
      else if (*end == "last_sample") exercise.task_end = assess::TaskEnd::last_sample;
      else problem(child_path(path, "end"), "must be knot_complete, last_event or last_sample, found '" + *end + "'");
    }
  }

  void read_criteria(const json& object, const std::string& path, const char* key,
                     std::vector<assess::Criterion>& out) {
    const json* list = get_array(object, path, key, false);
    if (!list) return;
    const std::string at = child_path(path, key);
    for (std::size_t i = 0; i < list->size(); ++i) {
      const json& item = (*list)[i];
      const std::string item_path = element_path(at, i);
      if (!expect(item, item_path, item.is_object(), "an object {metric, op, threshold}")) continue;
      check_keys(item, item_path, {"metric", "op", "threshold"});
      assess::Criterion criterion;
      auto metric = get_metric(item, item_path, "metric", true);
      auto op = get_string(item, item_path, "op", true);
      auto threshold = get_number(item, item_path, "threshold", true, -1e12, false, 1e12);
      bool op_ok = false;
      if (op) {
        op_ok = assess::parse_compare_op(*op, criterion.op);
        if (!op_ok) problem(child_path(item_path, "op"), "must be one of <=, <, >=, >, ==, found '" + *op + "'");
      }
      if (metric && op_ok && threshold) {
        criterion.metric = *metric;
        criterion.threshold = *threshold;
        out.push_back(criterion);
      }
    }
  }

  void read_rubric(const json& rubric, const std::string& path, assess::Rubric& out) {
    check_keys(rubric, path, {"version", "time_metric", "cutoff_s", "normaliser_s", "penalties", "criteria", "zero_if"});
    out.version = get_int(rubric, path, "version", true, 1, 1000000).value_or(1);
    if (auto metric = get_metric(rubric, path, "time_metric", false)) out.time_metric = *metric;
    out.cutoff_s = get_number(rubric, path, "cutoff_s", true, 0.0, true, 86400.0).value_or(out.cutoff_s);
    out.normaliser_s = get_number(rubric, path, "normaliser_s", false, 0.0, true, 86400.0).value_or(0.0);
    if (const json* penalties = get_array(rubric, path, "penalties", false)) {
      const std::string at = child_path(path, "penalties");
      for (std::size_t i = 0; i < penalties->size(); ++i) {
        const json& item = (*penalties)[i];
        const std::string item_path = element_path(at, i);
        if (!expect(item, item_path, item.is_object(), "an object {metric, weight}")) continue;
        check_keys(item, item_path, {"metric", "weight"});
        auto metric = get_metric(item, item_path, "metric", true);
        auto weight = get_number(item, item_path, "weight", true, 0.0, false, 1e6);
        if (metric && weight) out.penalties.push_back({*metric, *weight});
      }
    }
    read_criteria(rubric, path, "criteria", out.criteria);
    read_criteria(rubric, path, "zero_if", out.zero_if);
  }

  std::optional<fs::path> resolve_scene(const std::string& scene) {
    const fs::path relative(scene);
    std::vector<fs::path> candidates;
    if (relative.is_absolute()) {
      candidates.push_back(relative);
    } else {
      candidates.push_back(base_dir_ / relative);
      for (const fs::path& root : options_.scene_search_roots) candidates.push_back(root / relative);
    }
    for (const fs::path& candidate : candidates) {
      std::error_code error;
      if (fs::is_regular_file(candidate, error)) return candidate.lexically_normal();
    }
    return std::nullopt;
  }

  void check_references(Curriculum& curriculum) {
    std::map<std::string, std::size_t> index_of;  // exercise id -> index
    for (std::size_t i = 0; i < curriculum.exercises.size(); ++i) {
      const Exercise& exercise = curriculum.exercises[i];
      if (exercise.id.empty()) continue;
      auto [it, inserted] = index_of.emplace(exercise.id, i);
      if (!inserted)
        problem(child_path(exercise_paths_[i], "id"),
                "duplicate exercise id '" + exercise.id + "' (first at " + exercise_paths_[it->second] + ")");
    }
    std::map<std::string, std::size_t> module_of;
    for (std::size_t m = 0; m < curriculum.modules.size(); ++m) {
      const std::string& id = curriculum.modules[m].id;
      if (id.empty()) continue;
      auto [it, inserted] = module_of.emplace(id, m);
      if (!inserted)
        problem(child_path(module_paths_[m], "id"),
                "duplicate module id '" + id + "' (first at " + module_paths_[it->second] + ")");
    }

    for (std::size_t i = 0; i < curriculum.exercises.size(); ++i) {
      Exercise& exercise = curriculum.exercises[i];
      const std::string& path = exercise_paths_[i];
      if (!exercise.scene.empty()) {
        if (auto resolved = resolve_scene(exercise.scene)) {
          exercise.scene_path = *resolved;
        } else {
          std::vector<std::string> looked{base_dir_.string()};
          for (const fs::path& root : options_.scene_search_roots) looked.push_back(root.string());
          problem(child_path(path, "scene"), "scene file '" + exercise.scene + "' not found (looked in " +
                                                 join(looked) + ")");
        }
      }
      if (!explicit_prerequisites_.count(path)) {
        // Default unlock order: each exercise follows the one before it in the file.
        if (i > 0 && !curriculum.exercises[i - 1].id.empty()) exercise.prerequisites = {curriculum.exercises[i - 1].id};
        continue;
      }
      std::set<std::string> seen;
      for (std::size_t p = 0; p < exercise.prerequisites.size(); ++p) {
        const std::string& id = exercise.prerequisites[p];
        const std::string at = element_path(child_path(path, "prerequisites"), p);
        if (!index_of.count(id)) problem(at, "unknown exercise '" + id + "'");
        else if (!seen.insert(id).second) problem(at, "'" + id + "' listed twice");
      }
    }
    check_cycles(curriculum, index_of);
  }

  // Depth-first search with colours; each cycle is reported once, at the prerequisites of the
  // exercise where the search closed it.
  void check_cycles(const Curriculum& curriculum, const std::map<std::string, std::size_t>& index_of) {
    enum class Colour { white, grey, black };
    std::vector<Colour> colour(curriculum.exercises.size(), Colour::white);
    std::vector<std::size_t> stack;
    std::function<void(std::size_t)> visit = [&](std::size_t i) {
      colour[i] = Colour::grey;
      stack.push_back(i);
      for (const std::string& id : curriculum.exercises[i].prerequisites) {
        auto it = index_of.find(id);
        if (it == index_of.end()) continue;
        const std::size_t j = it->second;
        if (colour[j] == Colour::grey) {
          std::vector<std::string> cycle;
          for (auto k = std::find(stack.begin(), stack.end(), j); k != stack.end(); ++k)
            cycle.push_back(curriculum.exercises[*k].id);
          cycle.push_back(curriculum.exercises[j].id);
          problem(child_path(exercise_paths_[i], "prerequisites"), "prerequisite cycle: " + join(cycle, " -> "));
        } else if (colour[j] == Colour::white) {
          visit(j);
        }
      }
      stack.pop_back();
      colour[i] = Colour::black;
    };
    for (std::size_t i = 0; i < curriculum.exercises.size(); ++i)
      if (colour[i] == Colour::white && index_of.count(curriculum.exercises[i].id) &&
          index_of.at(curriculum.exercises[i].id) == i)
        visit(i);
  }

  std::string_view text_;
  std::string file_;
  fs::path base_dir_;
  const LoadOptions& options_;
  JsonLineIndex lines_;
  std::vector<Problem> problems_;
  std::vector<std::string> exercise_paths_;  // parallel to curriculum.exercises
  std::vector<std::string> module_paths_;    // parallel to curriculum.modules
  std::set<std::string> explicit_prerequisites_;
};

std::string describe(const std::vector<Problem>& problems) {
  std::string text = std::to_string(problems.size()) + (problems.size() == 1 ? " problem" : " problems") + ":";
  for (const Problem& p : problems) text += "\n  " + to_string(p);
  return text;
}

}  // namespace

const std::vector<std::string>& known_instruments() {
  static const std::vector<std::string> names = {"grasper", "needle_driver", "dissector", "scissors"};
  return names;
}

std::string GuidancePlan::device_spec(int hand) const {
  const fs::path& file = reference_path[hand];
  if (file.empty()) return "";
  if (file.extension() == ".lkrec") return "replay:" + file.string() + (hand == 0 ? "#left" : "#right");
  return "scripted:" + file.string();
}

const Exercise* Curriculum::find(std::string_view exercise_id) const {
  for (const Exercise& e : exercises)
    if (e.id == exercise_id) return &e;
  return nullptr;
}

assess::MetricOptions metric_options(const Exercise& exercise, assess::MetricOptions base) {
  base.task_start = exercise.task_start;
  base.task_end = exercise.task_end;
  base.required_knot = exercise.required_knot;
  return base;
}

std::string to_string(const Problem& problem) {
  std::string text = problem.file + ":" + std::to_string(problem.line) + ": ";
  if (!problem.path.empty()) text += problem.path + ": ";
  return text + problem.message;
}

CurriculumError::CurriculumError(std::vector<Problem> problems)
    : InputError(problems.empty() ? std::string() : problems.front().file,
                 problems.empty() ? std::string() : problems.front().path, describe(problems)),
      problems_(std::move(problems)) {}

ValidationResult validate_curriculum_text(std::string_view text, const std::string& file_label,
                                          const std::filesystem::path& base_dir, const LoadOptions& options) {
  return Validator(text, file_label, base_dir, options).run();
}

Curriculum load_curriculum(const std::filesystem::path& file, const LoadOptions& options) {
  const std::string text = read_input_file(file.string(), "curriculum file");
  ValidationResult result = validate_curriculum_text(text, file.string(), file.parent_path(), options);
  if (!result.problems.empty()) throw CurriculumError(std::move(result.problems));
  return std::move(result.curriculum);
}

}  // namespace lapknot::curriculum
