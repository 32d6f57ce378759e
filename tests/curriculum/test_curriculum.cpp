#include "lapknot/curriculum/curriculum.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "lapknot/common/content_hash.hpp"
#include "lapknot/curriculum/proficiency.hpp"

namespace lapknot::curriculum {
namespace {

namespace fs = std::filesystem;

// A scratch folder with a scene file, removed afterwards.
class CurriculumFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lapknot-curriculum-" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    write("scene.json", "{}\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& name, const std::string& text) {
    const fs::path path = dir_ / name;
    fs::create_directories(path.parent_path());
    std::ofstream(path) << text;
    return path;
  }

  std::vector<Problem> problems_of(const std::string& text, const LoadOptions& options = {}) {
    const fs::path file = write("curriculum.json", text);
    try {
      load_curriculum(file, options);
    } catch (const CurriculumError& e) {
      return e.problems();
    }
    return {};
  }

  fs::path dir_;
};

// text with the first occurrence of `from` replaced by `to` (which must occur).
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

constexpr const char* kValid = R"({
  "schema_version": 1,
  "id": "mini",
  "title": "Mini",
  "modules": [
    {
      "id": "m1",
      "title": "Module",
      "exercises": [
        {
          "id": "a",
          "title": "A",
          "scene": "scene.json",
          "instruments": {"left": "grasper", "right": "needle_driver"},
          "rubric": {"version": 1, "cutoff_s": 300, "criteria": [{"metric": "time", "op": "<=", "threshold": 60}]},
          "proficiency": {"consecutive": 2, "additional": 3},
          "practice_cap": 20
        },
        {
          "id": "b",
          "title": "B",
          "scene": "scene.json",
          "instruments": {"left": "grasper"},
          "required_knot": "square",
          "task": {"start": "first_sample", "end": "last_sample"},
          "rubric": {"version": 2, "cutoff_s": 450, "normaliser_s": 400,
                     "penalties": [{"metric": "knot.insecure", "weight": 20}],
                     "zero_if": [{"metric": "tissue.avulsion", "op": "==", "threshold": 1}]},
          "proficiency": {"consecutive": 1, "additional": 0},
          "prerequisites": [],
          "practice_cap": 5
        }
      ]
    }
  ]
}
)";

TEST_F(CurriculumFiles, ValidFileLoadsEveryField) {
  const fs::path file = write("curriculum.json", kValid);
  const Curriculum c = load_curriculum(file);
  EXPECT_EQ(c.id, "mini");
  EXPECT_EQ(c.content_hash, content_hash(kValid));
  ASSERT_EQ(c.modules.size(), 1u);
  EXPECT_EQ(c.modules[0].exercise_ids, (std::vector<std::string>{"a", "b"}));
  ASSERT_EQ(c.exercises.size(), 2u);
  const Exercise& a = c.exercises[0];
  EXPECT_EQ(a.module_id, "m1");
  EXPECT_EQ(a.scene_path, (dir_ / "scene.json").lexically_normal());
  EXPECT_EQ(a.instruments.right, "needle_driver");
  EXPECT_EQ(a.rubric.cutoff_s, 300.0);
  ASSERT_EQ(a.rubric.criteria.size(), 1u);
  EXPECT_EQ(a.rubric.criteria[0].op, assess::CompareOp::less_equal);
  EXPECT_EQ(a.rubric.criteria[0].threshold, 60.0);
  EXPECT_TRUE(a.prerequisites.empty());  // the first exercise follows nothing
  const Exercise& b = *c.find("b");
  EXPECT_EQ(b.required_knot, KnotType::kSquare);
  EXPECT_EQ(b.rubric.required_knot, KnotType::kSquare);
  EXPECT_EQ(b.rubric.version, 2);
  EXPECT_EQ(b.rubric.normaliser_s, 400.0);
  EXPECT_EQ(b.rubric.penalties[0].metric, "knot.insecure");
  EXPECT_EQ(b.rubric.zero_if[0].op, assess::CompareOp::equal);
  EXPECT_TRUE(b.prerequisites.empty());  // explicit [] overrides the default chain
  EXPECT_EQ(b.task_start, assess::TaskStart::first_sample);
  const assess::MetricOptions options = metric_options(b);
  EXPECT_EQ(options.task_end, assess::TaskEnd::last_sample);
  EXPECT_EQ(options.required_knot, KnotType::kSquare);
  EXPECT_EQ(c.find("zzz"), nullptr);
}

TEST_F(CurriculumFiles, AbsentPrerequisitesMeanThePreviousExercise) {
  const std::string text = replaced(kValid, "          \"prerequisites\": [],\n", "");
  const Curriculum c = load_curriculum(write("curriculum.json", text));
  EXPECT_EQ(c.exercises[1].prerequisites, (std::vector<std::string>{"a"}));
}

constexpr const char* kBroken = R"({
  "schema_version": 2,
  "id": "broken",
  "title": "Broken",
  "colour": "blue",
  "modules": [
    {
      "id": "m1",
      "title": "Module",
      "exercises": [
        {
          "id": "a",
          "title": 7,
          "scene": "missing-scene.json",
          "instruments": {"left": "spoon"},
          "rubric": {"version": 1, "cutoff_s": -5, "criteria": [{"metric": "tme", "op": "=<", "threshold": 60}]},
          "proficiency": {"consecutive": 0, "additional": 3},
          "practice_cap": 2,
          "prerequisites": ["nope"]
        },
        {
          "id": "a",
          "title": "Again",
          "scene": "scene.json",
          "instruments": {"right": "grasper"},
          "required_knot": "bowline",
          "rubric": {"version": 1, "cutoff_s": 300},
          "proficiency": {"consecutive": 2, "additional": 1.5},
          "practice_cap": 10
        },
        {
          "title": "No id",
          "scene": "scene.json",
          "instruments": {"left": "grasper"},
          "rubric": {"version": 1, "cutoff_s": 300},
          "proficiency": {"consecutive": 1, "additional": 0},
          "practice_cap": 3
        }
      ]
    }
  ]
}
)";

struct Expected {
  std::string path;
  int line;
  std::string fragment;  // part of the message
};

TEST_F(CurriculumFiles, BrokenFileReportsEveryProblemWithPathAndLine) {
  const std::vector<Problem> problems = problems_of(kBroken);
  const std::string e0 = "modules[0].exercises[0].", e1 = "modules[0].exercises[1].", e2 = "modules[0].exercises[2].";
  const std::vector<Expected> expected = {
      {"schema_version", 2, "must be between 1 and 1, found 2"},
      {"colour", 5, "unknown key"},
      {e0 + "title", 13, "expected a string, found an integer"},
      {e0 + "scene", 14, "scene file 'missing-scene.json' not found"},
      {e0 + "instruments.left", 15, "unknown instrument 'spoon'"},
      {e0 + "rubric.cutoff_s", 16, "must be > 0"},
      {e0 + "rubric.criteria[0].metric", 16, "unknown metric 'tme'"},
      {e0 + "rubric.criteria[0].op", 16, "must be one of <=, <, >=, >, =="},
      {e0 + "proficiency.consecutive", 17, "must be between 1 and 1000, found 0"},
      {e0 + "practice_cap", 18, "must be at least consecutive + additional = 4, found 2"},
      {e0 + "prerequisites[0]", 19, "unknown exercise 'nope'"},
      {e1 + "id", 22, "duplicate exercise id 'a'"},
      {e1 + "required_knot", 26, "unknown knot type 'bowline'"},
      {e1 + "proficiency.additional", 28, "expected an integer, found a number with a fraction"},
      {e2 + "id", 31, "required key missing"},
  };
  for (const Expected& want : expected) {
    bool found = false;
    for (const Problem& p : problems)
      found = found || (p.path == want.path && p.line == want.line && p.message.find(want.fragment) != std::string::npos);
    EXPECT_TRUE(found) << "missing: line " << want.line << " " << want.path << ": " << want.fragment;
  }
  EXPECT_EQ(problems.size(), expected.size());
  for (const Problem& p : problems) {
    EXPECT_EQ(p.file, (dir_ / "curriculum.json").string());
    EXPECT_FALSE(p.message.empty());
  }
}

TEST_F(CurriculumFiles, ErrorMessageListsAllProblemsAndNamesTheFile) {
  const fs::path file = write("curriculum.json", kBroken);
  try {
    load_curriculum(file);
    FAIL() << "expected CurriculumError";
  } catch (const InputError& e) {
    const std::string text = e.what();
    EXPECT_NE(text.find("15 problems"), std::string::npos) << text;
    EXPECT_NE(text.find(file.string() + ":13: modules[0].exercises[0].title: expected a string"), std::string::npos)
        << text;
    EXPECT_EQ(e.source(), file.string());
  }
}

TEST_F(CurriculumFiles, SyntaxErrorGivesItsLine) {
  const auto problems = problems_of("{\n  \"schema_version\": 1,\n  \"id\": \"x\"\n  \"title\": \"y\"\n}\n");
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].line, 4);
  EXPECT_NE(problems[0].message.find("not valid JSON"), std::string::npos);
}

// Issue 28.5: a number no double holds is a problem naming its field and line (it was exit 4).
TEST_F(CurriculumFiles, OutOfRangeNumberIsAProblemNamingTheField) {
  const auto problems = problems_of("{\n  \"schema_version\": 1,\n  \"id\": \"x\",\n  \"modules\": [1e999]\n}\n");
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].path, "modules[0]");
  EXPECT_EQ(problems[0].line, 4);
  EXPECT_NE(problems[0].message.find("out of range"), std::string::npos) << problems[0].message;
}

TEST_F(CurriculumFiles, DuplicateKeysAreReported) {
  const std::string text = replaced(kValid, "\"title\": \"Mini\",", "\"title\": \"Mini\", \"id\": \"again\",");
  const auto problems = problems_of(text);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].path, "id");
  EXPECT_EQ(problems[0].line, 4);
  EXPECT_NE(problems[0].message.find("duplicate key (first at line 3)"), std::string::npos);
}

TEST_F(CurriculumFiles, PrerequisiteCyclesAreReported) {
  // a needs b, b needs a.
  const std::string text =
      replaced(replaced(kValid, "\"practice_cap\": 20", "\"practice_cap\": 20, \"prerequisites\": [\"b\"]"),
               "\"prerequisites\": [],", "\"prerequisites\": [\"a\"],");
  const auto problems = problems_of(text);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].message, "prerequisite cycle: a -> b -> a");
  EXPECT_EQ(problems[0].path, "modules[0].exercises[1].prerequisites");
  EXPECT_EQ(problems[0].line, 30);
}

TEST_F(CurriculumFiles, SelfPrerequisiteIsACycle) {
  const std::string text = replaced(kValid, "\"prerequisites\": [],", "\"prerequisites\": [\"b\"],");
  const auto problems = problems_of(text);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].message, "prerequisite cycle: b -> b");
}

TEST_F(CurriculumFiles, ScenesAreFoundInSearchRoots) {
  const std::string text = replaced(kValid, "\"scene.json\"", "\"scenes/deep.json\"");
  ASSERT_EQ(problems_of(text).size(), 1u);  // not next to the curriculum
  const fs::path root = dir_ / "root";
  write("root/scenes/deep.json", "{}");
  LoadOptions options;
  options.scene_search_roots = {dir_ / "elsewhere", root};
  EXPECT_TRUE(problems_of(text, options).empty());
  const Curriculum c = load_curriculum(dir_ / "curriculum.json", options);
  EXPECT_EQ(c.exercises[0].scene_path, (root / "scenes/deep.json").lexically_normal());
}

TEST_F(CurriculumFiles, WrongTopLevelShapes) {
  auto first = [&](const std::string& text) {
    auto problems = problems_of(text);
    return problems.empty() ? std::string() : problems[0].path + ": " + problems[0].message;
  };
  EXPECT_EQ(first("[]"), ": expected an object at the top level, found an array");
  EXPECT_EQ(first(R"({"schema_version": 1, "id": "x", "title": "y", "modules": {}})"),
            "modules: expected an array, found an object");
  EXPECT_EQ(first(R"({"schema_version": 1, "id": "x", "title": "y", "modules": []})"),
            "modules: must list at least one module");
  EXPECT_EQ(first(R"({"schema_version": 1, "id": "", "title": "y", "modules": []})"), "id: must not be empty");
}

TEST_F(CurriculumFiles, UnreadableFileIsAnInputError) {
  EXPECT_THROW(load_curriculum(dir_ / "absent.json"), InputError);
}

// A bundled curriculum (data/curricula/NAME); a problem in it fails the test, listed.
Curriculum load_bundled(const std::string& name) {
  try {
    return load_curriculum(fs::path(LAPKNOT_SOURCE_DIR) / "data/curricula" / name);
  } catch (const CurriculumError& e) {
    ADD_FAILURE() << e.what();
    return {};
  }
}

// The bundled curriculum, with the FLS targets of domain.md section 5.
TEST(BundledCurriculum, LoadsCleanlyWithTheFlsTargets) {
  const Curriculum c = load_bundled("fls-knot-tying.json");
  ASSERT_FALSE(c.exercises.empty());
  std::vector<std::string> ids;
  for (const Exercise& e : c.exercises) ids.push_back(e.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"thread-handling", "needle-handoff", "needle-pass", "single-throw",
                                           "square-knot", "surgeons-knot", "fls-intracorporeal"}));
  const Exercise& fls = *c.find("fls-intracorporeal");
  EXPECT_EQ(fls.required_knot, KnotType::kFlsIntracorporeal);
  EXPECT_EQ(fls.rubric.cutoff_s, 600.0);
  EXPECT_EQ(fls.proficiency.consecutive, 2);
  EXPECT_EQ(fls.proficiency.additional, 10);
  EXPECT_EQ(fls.practice_cap, 80);
  auto criterion = [&](const std::string& metric) -> const assess::Criterion* {
    for (const auto& k : fls.rubric.criteria)
      if (k.metric == metric) return &k;
    return nullptr;
  };
  ASSERT_NE(criterion("time"), nullptr);
  EXPECT_EQ(criterion("time")->threshold, 112.0);
  EXPECT_EQ(criterion("time")->op, assess::CompareOp::less_equal);
  ASSERT_NE(criterion("puncture.error_max"), nullptr);
  EXPECT_EQ(criterion("puncture.error_max")->threshold, 1.0);
  ASSERT_NE(criterion("knot.secure"), nullptr);
  EXPECT_EQ(criterion("knot.secure")->op, assess::CompareOp::equal);
  EXPECT_EQ(c.find("square-knot")->required_knot, KnotType::kSquare);
  EXPECT_EQ(c.find("surgeons-knot")->required_knot, KnotType::kSurgeon);
  for (const Exercise& e : c.exercises) EXPECT_TRUE(fs::is_regular_file(e.scene_path)) << e.id;
  EXPECT_EQ(c.find("fls-intracorporeal")->scene_path.filename(), "fls-suture.json");  // the whole task: pass, then tie

  std::ifstream in(fs::path(LAPKNOT_SOURCE_DIR) / "data/curricula/fls-knot-tying.json", std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  EXPECT_EQ(c.content_hash, content_hash(bytes.str()));

  // A fresh trainee can start only the first exercise.
  const auto states = evaluate_curriculum(c, {});
  EXPECT_EQ(states[0].status, ExerciseStatus::open);
  for (std::size_t i = 1; i < states.size(); ++i) EXPECT_EQ(states[i].status, ExerciseStatus::locked);
}

// Guidance (issue 31): a one-exercise curriculum whose exercise has `guidance` (a JSON object's
// text), with reference files beside it.
class GuidedCurriculumFiles : public CurriculumFiles {
 protected:
  void SetUp() override {
    CurriculumFiles::SetUp();
    write("expert-left.json", "{}\n");
    write("expert.lkrec", "x");
  }
};

std::string with_guidance(const std::string& guidance) {
  return R"({"schema_version": 1, "id": "g", "title": "G", "modules": [{"id": "m", "title": "M", "exercises": [
    {"id": "tie", "title": "Tie", "scene": "scene.json", "instruments": {"left": "grasper", "right": "needle_driver"},
     "rubric": {"version": 1, "cutoff_s": 120},
     "proficiency": {"consecutive": 1, "additional": 0}, "practice_cap": 10,
     "guidance": )" +
         guidance + "}]}]}";
}

// "path: message" of every problem, one per line.
std::string listed(const std::vector<Problem>& problems) {
  std::string out;
  for (const Problem& p : problems) out += p.path + ": " + p.message + "\n";
  return out;
}

constexpr const char* kStages = R"("stages": [{"level": 1, "passes": 2}, {"level": 0.5, "passes": 1}, {"level": 0}])";

TEST_F(GuidedCurriculumFiles, AValidPlanLoadsWithItsReferencesGainsAndStages) {
  const std::string text = with_guidance(R"({"reference": {"left": "expert-left.json", "right": "expert.lkrec"},
      "mode": "time_indexed", "stiffness_N_per_m": 150, "damping_Ns_per_m": 1.5, "max_force_N": 2, "look_ahead_s": 0.5, )" +
                                         std::string(kStages) + "}");
  const Curriculum c = load_curriculum(write("curriculum.json", text));
  const Exercise& e = *c.find("tie");
  ASSERT_TRUE(e.guidance);
  const GuidancePlan& plan = *e.guidance;
  EXPECT_EQ(plan.gains.mode, hw::GuidanceMode::time_indexed);
  EXPECT_EQ(plan.gains.stiffness_N_per_m, 150);
  EXPECT_EQ(plan.gains.damping_Ns_per_m, 1.5);
  EXPECT_EQ(plan.gains.max_force_N, 2);
  EXPECT_EQ(plan.gains.look_ahead_s, 0.5);
  ASSERT_EQ(plan.stages.size(), 3u);
  EXPECT_EQ(plan.stages[1].level, 0.5);
  EXPECT_EQ(plan.stages[1].passes, 1);
  EXPECT_EQ(plan.device_spec(0), "scripted:" + (dir_ / "expert-left.json").lexically_normal().string());
  EXPECT_EQ(plan.device_spec(1), "replay:" + (dir_ / "expert.lkrec").lexically_normal().string() + "#right");
}

TEST_F(GuidedCurriculumFiles, GainsOutsideTheSafeRangeNameTheFieldAndTheRange) {
  const std::string problems = listed(problems_of(with_guidance(R"({"reference": {"left": "expert-left.json"},
      "stiffness_N_per_m": 900, "damping_Ns_per_m": -1, "max_force_N": 30, "mode": "magnetic", )" +
                                                    std::string(kStages) + "}")));
  const std::string at = "modules[0].exercises[0].guidance.";
  EXPECT_NE(problems.find(at + "stiffness_N_per_m: must be >= 0 and <= 500, found 900"), std::string::npos) << problems;
  EXPECT_NE(problems.find(at + "damping_Ns_per_m: must be >= 0 and <= 5, found -1"), std::string::npos) << problems;
  EXPECT_NE(problems.find(at + "max_force_N: must be >= 0 and <= 5, found 30"), std::string::npos) << problems;
  EXPECT_NE(problems.find(at + "mode: unknown mode 'magnetic' (allowed: time_indexed, nearest_ahead)"), std::string::npos) << problems;
  // Each problem names the file and a line.
  for (const Problem& p : problems_of(with_guidance(R"({"reference": {"left": "expert-left.json"}, "stiffness_N_per_m": 900, )" +
                                                   std::string(kStages) + "}"))) {
    EXPECT_EQ(fs::path(p.file).filename(), "curriculum.json");
    EXPECT_GT(p.line, 0);
  }
}

TEST_F(GuidedCurriculumFiles, StagesMustFadeToAnUnguidedLastStage) {
  const std::string at = "modules[0].exercises[0].guidance.stages";
  const std::string reference = R"({"reference": {"left": "expert-left.json"}, )";
  std::string p = listed(problems_of(with_guidance(reference + R"("stages": [{"level": 0.5, "passes": 1}, {"level": 1, "passes": 1}, {"level": 0}]})")));
  EXPECT_NE(p.find(at + "[1].level: guidance must fade: 1 is above the stage before (0.5)"), std::string::npos) << p;
  p = listed(problems_of(with_guidance(reference + R"("stages": [{"level": 1, "passes": 1}, {"level": 0.5}]})")));
  EXPECT_NE(p.find(at + "[1].level: the last stage must be unguided (level 0), found 0.5"), std::string::npos) << p;
  p = listed(problems_of(with_guidance(reference + R"("stages": [{"level": 1}, {"level": 0, "passes": 3}]})")));
  EXPECT_NE(p.find(at + "[0].passes: required key missing"), std::string::npos) << p;
  EXPECT_NE(p.find(at + "[1].passes: the last stage has no passes"), std::string::npos) << p;
  p = listed(problems_of(with_guidance(reference + R"("stages": [{"level": 0}]})")));
  EXPECT_NE(p.find(at + ": needs at least two stages"), std::string::npos) << p;
  p = listed(problems_of(with_guidance(reference + R"("stages": [{"level": 1.5, "passes": 0}, {"level": 0, "colour": 1}]})")));
  EXPECT_NE(p.find(at + "[0].level: must be >= 0 and <= 1, found 1.5"), std::string::npos) << p;
  EXPECT_NE(p.find(at + "[0].passes: must be between 1 and 1000, found 0"), std::string::npos) << p;
  EXPECT_NE(p.find(at + "[1].colour: unknown key"), std::string::npos) << p;
}

TEST_F(GuidedCurriculumFiles, ReferencesMustExistAndBeTrajectoriesOrRecordings) {
  const std::string at = "modules[0].exercises[0].guidance.reference";
  std::string p = listed(problems_of(with_guidance(R"({"reference": {"left": "missing.json", "right": "scene.txt"}, )" + std::string(kStages) + "}")));
  EXPECT_NE(p.find(at + ".left: reference file 'missing.json' not found"), std::string::npos) << p;
  EXPECT_NE(p.find(at + ".right: 'scene.txt' is neither a trajectory (.json) nor a recording (.lkrec)"), std::string::npos) << p;
  p = listed(problems_of(with_guidance(R"({"reference": {}, )" + std::string(kStages) + "}")));
  EXPECT_NE(p.find(at + ": needs at least one of left, right"), std::string::npos) << p;
  p = listed(problems_of(with_guidance(std::string("{") + kStages + "}")));
  EXPECT_NE(p.find(at + ": required key missing"), std::string::npos) << p;
}

TEST_F(GuidedCurriculumFiles, CueAmplitudesAreSetForThePlanAndOverriddenByAStageKeyByKey) {
  const std::string text = with_guidance(R"({"reference": {"left": "expert-left.json"},
      "cues": {"detent_N": 0.4, "vibration_N": 0.2, "square_N": 0.7},
      "stages": [{"level": 1, "passes": 2}, {"level": 0.5, "passes": 1, "cues": {"square_N": 1, "detent_N": 0}}, {"level": 0}]})");
  const Curriculum c = load_curriculum(write("curriculum.json", text));
  const GuidancePlan& plan = *c.find("tie")->guidance;
  EXPECT_EQ(plan.cues.detent_N, 0.4);
  EXPECT_EQ(plan.cues.vibration_N, 0.2);
  EXPECT_EQ(plan.cues.square_N, 0.7);
  EXPECT_EQ(plan.stages[0].cues.square_N, 0.7);  // the plan's
  EXPECT_EQ(plan.stages[1].cues.square_N, 1.0);  // its own
  EXPECT_EQ(plan.stages[1].cues.detent_N, 0.0);
  EXPECT_EQ(plan.stages[1].cues.vibration_N, 0.2);  // not overridden: the plan's
  EXPECT_EQ(plan.stages[2].cues.detent_N, 0.4);
  // The timings are not curriculum fields: the defaults.
  EXPECT_EQ(plan.stages[1].cues.square_s, hw::CueGains{}.square_s);
  EXPECT_EQ(plan.stages[1].cues.vibration_Hz, hw::CueGains{}.vibration_Hz);
  // Without `cues`: the defaults of hw/cues.hpp.
  const Curriculum plain = load_curriculum(write("plain.json", with_guidance(R"({"reference": {"left": "expert-left.json"}, )" + std::string(kStages) + "}")));
  EXPECT_EQ(plain.find("tie")->guidance->stages[0].cues.square_N, hw::CueGains{}.square_N);
}

TEST_F(GuidedCurriculumFiles, CueAmplitudesOutsideZeroToOneNewtonNameTheFileTheFieldAndTheRange) {
  const std::vector<Problem> problems = problems_of(with_guidance(R"({"reference": {"left": "expert-left.json"},
      "cues": {"detent_N": 1.5, "buzz_N": 0.1},
      "stages": [{"level": 1, "passes": 2, "cues": {"square_N": -0.2, "vibration_N": "loud"}}, {"level": 0}]})"));
  const std::string p = listed(problems);
  const std::string at = "modules[0].exercises[0].guidance.";
  EXPECT_NE(p.find(at + "cues.detent_N: must be >= 0 and <= 1, found 1.5"), std::string::npos) << p;
  EXPECT_NE(p.find(at + "cues.buzz_N: unknown key"), std::string::npos) << p;
  EXPECT_NE(p.find(at + "stages[0].cues.square_N: must be >= 0 and <= 1, found -0.2"), std::string::npos) << p;
  EXPECT_NE(p.find(at + "stages[0].cues.vibration_N: expected a number"), std::string::npos) << p;
  for (const Problem& problem : problems) {
    EXPECT_EQ(fs::path(problem.file).filename(), "curriculum.json");
    EXPECT_GT(problem.line, 0);
  }
}

TEST_F(GuidedCurriculumFiles, APlannedReferenceFollowsTheVirtualTraineeAndNeedsARequiredKnot) {
  const std::string planned = R"({"reference": "planned", )" + std::string(kStages) + "}";
  std::string text = with_guidance(planned);
  const std::string knotless = listed(problems_of(text));
  EXPECT_NE(knotless.find("modules[0].exercises[0].guidance.reference: \"planned\" follows the virtual trainee's plan for the required knot: "
                          "the exercise has no required_knot"),
            std::string::npos)
      << knotless;
  text.replace(text.find(R"("rubric")"), 0, R"("required_knot": "square", )");
  const Curriculum c = load_curriculum(write("curriculum.json", text));
  const GuidancePlan& plan = *c.find("tie")->guidance;
  EXPECT_TRUE(plan.planned);
  EXPECT_EQ(plan.device_spec(0), "");
  EXPECT_EQ(plan.device_spec(1), "");
  const std::string other = listed(problems_of(with_guidance(R"({"reference": "expert", )" + std::string(kStages) + "}")));
  EXPECT_NE(other.find("guidance.reference: 'expert': a reference is an object {left, right} of files, or \"planned\""), std::string::npos) << other;
}

TEST(BundledCurriculum, TheGuidedTiesLoadWithAFadingSingleThrow) {
  const Curriculum c = load_bundled("guided-ties.json");
  ASSERT_FALSE(c.exercises.empty());
  const Exercise* e = c.find("tie-single-throw-guided");
  ASSERT_NE(e, nullptr);
  ASSERT_TRUE(e->guidance);
  ASSERT_GE(e->guidance->stages.size(), 3u);
  EXPECT_EQ(e->guidance->stages.front().level, 1.0);
  EXPECT_EQ(e->guidance->stages.back().level, 0.0);
  EXPECT_TRUE(fs::is_regular_file(e->guidance->reference_path[0]));
  EXPECT_TRUE(fs::is_regular_file(e->guidance->reference_path[1]));
  // The square knot follows the virtual trainee's plan, its tap lighter at the half stage.
  const Exercise* planned = c.find("tie-square-knot-planned");
  ASSERT_NE(planned, nullptr);
  ASSERT_TRUE(planned->guidance);
  EXPECT_TRUE(planned->guidance->planned);
  EXPECT_EQ(planned->required_knot, KnotType::kSquare);
  ASSERT_EQ(planned->guidance->stages.size(), 3u);
  EXPECT_EQ(planned->guidance->stages[0].cues.square_N, 0.6);
  EXPECT_EQ(planned->guidance->stages[1].cues.square_N, 0.4);
  EXPECT_EQ(planned->prerequisites, std::vector<std::string>{"tie-single-throw-guided"});
}

}  // namespace
}  // namespace lapknot::curriculum
