// data/experts.json and its reader: every expert run names files that exist and an exercise of a
// bundled curriculum with the same scene and knot; bad content names the file and the field.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "lapknot/common/error.hpp"
#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/training/varied.hpp"

using namespace lapknot;

namespace {
const std::string kRoot = LAPKNOT_SOURCE_DIR;

std::string write_temp(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("lapknot-varied-" + std::to_string(::getpid()) + "-" + name);
  std::ofstream(p) << text;
  return p.string();
}

std::string load_error(const std::string& text) {
  const std::string path = write_temp("bad.json", text);
  try {
    training::load_experts(path);
  } catch (const InputError& e) {
    std::filesystem::remove(path);
    return e.what();
  }
  std::filesystem::remove(path);
  return "";
}
}  // namespace

TEST(Experts, EveryBundledExpertRunIsAnExerciseOfABundledCurriculum) {
  const auto experts = training::load_experts(kRoot + "/data/experts.json");
  ASSERT_EQ(experts.size(), 7u);
  std::vector<curriculum::Curriculum> curricula = {
      curriculum::load_curriculum(kRoot + "/data/curricula/fls-knot-tying.json"),
      curriculum::load_curriculum(kRoot + "/data/curricula/instrument-ties.json")};
  for (const auto& e : experts) {
    SCOPED_TRACE(e.exercise);
    const curriculum::Exercise* exercise = nullptr;
    for (const auto& c : curricula) exercise = exercise ? exercise : c.find(e.exercise);
    ASSERT_NE(exercise, nullptr);
    EXPECT_TRUE(std::filesystem::equivalent(exercise->scene_path, e.scene_path));
    EXPECT_EQ(exercise->required_knot, e.knot);
    for (const auto& t : e.trajectory_paths) EXPECT_TRUE(std::filesystem::is_regular_file(t)) << t;
    EXPECT_GT(e.duration_s, 0.0);
  }
}

TEST(Experts, BadContentNamesTheField) {
  const std::string entry = R"({"exercise": "x", "scene": "s.json", "left": "l.json", "right": "r.json", "knot": null, )";
  EXPECT_NE(load_error(R"({"schema_version": 1, "experts": [)" + entry + R"("duration": -1}]})").find("experts[0].duration"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"schema_version": 1, "experts": [)" + entry + R"("duration": 5, "speed": 2}]})").find("speed"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"schema_version": 1, "experts": [)" + entry + R"("duration": 5}, )" + entry +
                       R"("duration": 5}]})").find("experts[1].exercise: 'x' is listed twice"),
            std::string::npos);
}

TEST(Experts, AVariedRunLastsTheExpertsDurationAtThePersonsTempoPlusDelayAndPause) {
  training::ExpertRun expert;
  expert.duration_s = 12;
  hw::HandVariation person;
  person.tempo = 1.2;
  person.delay_s = 0.05;
  person.pause_at_s = 3;
  person.pause_s = 2;
  EXPECT_DOUBLE_EQ(training::varied_duration(expert, person), 10 + 0.05 + 2);
}
