// Scene files: strict validation with clear messages, derived switches, and the bundled scenes.
#include "lapknot/engine/scene.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "lapknot/common/error.hpp"

using namespace lapknot;
using engine::parse_scene;

namespace {
nlohmann::json minimal() {
  return nlohmann::json::parse(R"({
    "thread": {"material": {"length": 0.1, "nodes": 20}},
    "shape": {"straight": {"start": [0, 0, 0], "direction": [1, 0, 0]}},
    "integrator": {"method": "implicit-euler", "dt": 0.001},
    "duration": 0.05,
    "controls": [{"node": 0, "kind": "pinned"}]
  })");
}

// Expects an InputError whose field and message contain the given words.
void expect_refused(const nlohmann::json& scene, const std::string& field, const std::string& words) {
  try {
    parse_scene(scene, "scene.json");
    ADD_FAILURE() << "accepted a scene with a bad " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "scene.json");
    EXPECT_NE(e.field().find(field), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(Scene, MinimalSceneLoadsWithDerivedSwitches) {
  const auto scene = parse_scene(minimal(), "scene.json");
  EXPECT_EQ(scene.model.node_count, 20);
  EXPECT_TRUE(scene.model.terms.gravity);
  // A straight thread held by a pin: nothing can touch itself, nothing twists.
  EXPECT_FALSE(scene.model.terms.self_contact);
  EXPECT_FALSE(scene.model.terms.twist);
  auto moving = minimal();
  moving["controls"][0] = nlohmann::json::parse(
      R"({"node": -1, "kind": "keyframes", "keyframes": [{"t": 0.1, "offset": [0, 0.01, 0], "torsion": 1.0}]})");
  const auto driven = parse_scene(moving, "scene.json");
  EXPECT_EQ(driven.controls[0].node, 19);
  EXPECT_TRUE(driven.model.terms.self_contact);
  EXPECT_TRUE(driven.model.terms.twist);
  EXPECT_NEAR((driven.controls[0].keyframes[0].position - driven.initial.position[19]).norm(), 0.01, 1e-15);
}

TEST(Scene, RefusesBadFieldsNamingThemAndTheirRange) {
  auto s = minimal();
  s["thread"]["material"]["density"] = -5;
  expect_refused(s, "thread.material.density", "allowed");
  s = minimal();
  s["thread"]["material"]["length"] = 0;
  expect_refused(s, "thread.material.length", "allowed (0");
  s = minimal();
  s["integrator"]["dt"] = 0;
  expect_refused(s, "integrator.dt", "allowed (0");
  s = minimal();
  s["controls"][0]["node"] = 20;
  expect_refused(s, "controls[0].node", "allowed -20 to 19");
  s = minimal();
  s["colour"] = "blue";
  expect_refused(s, "colour", "unknown field");
  s = minimal();
  s["thread"]["springs"] = nlohmann::json::parse(
      R"({"node_count": 10, "link_rest_length": 0.01, "node_mass": -1, "stretch_stiffness": 10})");
  s["thread"].erase("material");
  expect_refused(s, "thread.springs.node_mass", "allowed (0");
  s = minimal();
  s["integrator"]["method"] = "rk4";
  expect_refused(s, "integrator.method", "implicit-euler");
  s = minimal();
  s["controls"].push_back(nlohmann::json::parse(R"({"node": 0, "kind": "pinned"})"));
  expect_refused(s, "controls[1].node", "twice");
  s = minimal();
  s["controls"][0] = nlohmann::json::parse(R"({"node": 3, "kind": "keyframes", "keyframes": [
      {"t": 0.2, "offset": [0, 0, 0]}, {"t": 0.1, "offset": [0, 0, 0]}]})");
  expect_refused(s, "controls[0].keyframes[1].t", "increase");
  s = minimal();
  s["shape"] = nlohmann::json::parse(R"({"points": [[0, 0, 0], [0.01, 0, 0]]})");
  expect_refused(s, "shape", "shorter than the thread");
}

// Issue 28.5: 1e999 in a scene file is bad input naming the file and the field (it was exit 4).
TEST(Scene, OutOfRangeNumberInTheFileNamesItsField) {
  const std::string path = (std::filesystem::temp_directory_path() / ("lapknot-scene-" + std::to_string(::getpid()) + ".json")).string();
  std::string text = minimal().dump(2);
  const std::string length = "\"length\": ";
  const std::size_t at = text.find(length);
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at + length.size(), text.find_first_of(",\n}", at + length.size()) - at - length.size(), "1e999");
  std::ofstream(path) << text;
  try {
    engine::load_scene(path);
    ADD_FAILURE() << "accepted 1e999";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), path);
    EXPECT_EQ(e.field(), "thread.material.length") << e.what();
    EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  try {
    engine::load_scene(std::filesystem::temp_directory_path().string());
    ADD_FAILURE() << "read a directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

// Issue 28.10: a scene could ask for a million nodes, 1e10 steps or a frame per step; past the
// limits (docs/scenes.md, "Limits") it is refused with the allowed range.
TEST(Scene, RefusesUnboundedWorkNamingTheLimit) {
  auto s = minimal();
  s["thread"]["material"]["nodes"] = engine::kMaxSceneNodes + 1;
  expect_refused(s, "thread.material.nodes", "allowed 2 to 10000");
  s = minimal();
  s["thread"] = nlohmann::json::parse(R"({"springs": {"node_count": 1000000, "link_rest_length": 0.001,
                                          "node_mass": 1e-6, "stretch_stiffness": 1}})");
  expect_refused(s, "thread.springs.node_count", "allowed 2 to 10000");
  s = minimal();
  s["duration"] = 1e4;
  s["integrator"]["dt"] = 1e-6;  // 1e10 steps
  expect_refused(s, "duration", "allowed at most 10000000 steps");
  s = minimal();
  s["duration"] = 1e4;  // 1e7 steps: allowed, with the default 100 frames
  EXPECT_NO_THROW(parse_scene(s, "scene.json"));
  s["output_interval"] = 0.001;  // a frame per step: 1e7 frames
  expect_refused(s, "output_interval", "allowed at most 100000 frames");
  s = minimal();
  s["thread"]["material"]["nodes"] = engine::kMaxSceneNodes;
  s["duration"] = 50;
  s["output_interval"] = 0.01;  // 5001 frames of 10000 nodes
  expect_refused(s, "output_interval", "frames x nodes");
}

// Issue 28.12: a description that is not text was accepted unread.
TEST(Scene, DescriptionMustBeText) {
  auto s = minimal();
  s["description"] = 5;
  expect_refused(s, "description", "must be a string");
  s["description"] = "a thread";
  EXPECT_NO_THROW(parse_scene(s, "scene.json"));
}

TEST(Scene, SilkPresetAndBendingFractionAreRead) {
  auto s = minimal();
  s["thread"]["material"]["preset"] = "nylon-3-0";
  const auto nylon = parse_scene(s, "scene.json");
  s["thread"]["material"]["preset"] = "silk-2-0";
  const auto silk = parse_scene(s, "scene.json");
  EXPECT_EQ(silk.model.diameter, 0.3e-3);
  // 8.7 GPa against 3 GPa, (0.3 / 0.2)^4 in I, 1% kept by the braid.
  EXPECT_NEAR(silk.model.bend_stiffness[5] / nylon.model.bend_stiffness[5], 0.01 * 8.7 / 3 * std::pow(1.5, 4), 1e-9);
  s["thread"]["material"]["bending_fraction"] = 0.02;
  EXPECT_NEAR(parse_scene(s, "scene.json").model.bend_stiffness[5] / silk.model.bend_stiffness[5], 2, 1e-9);
  s["thread"]["material"]["bending_fraction"] = 1.5;
  expect_refused(s, "thread.material.bending_fraction", "allowed");
  s = minimal();
  s["thread"]["material"]["preset"] = "catgut";
  expect_refused(s, "thread.material.preset", "silk-2-0");
}

TEST(Scene, ExplicitSchemeKnowsItsLimit) {
  auto s = minimal();
  s["integrator"] = nlohmann::json::parse(R"({"method": "semi-implicit-euler", "dt": 0.001, "substeps": "none"})");
  expect_refused(s, "integrator.dt", "stability limit");
  // With automatic sub-steps it runs, and the steps stay within the limit.
  s["integrator"]["substeps"] = "auto";
  s["duration"] = 0.002;
  const auto scene = parse_scene(s, "scene.json");
  const auto limit = physics::explicit_stability_limit(scene.model).dt_max;
  const auto result = engine::run_scene(scene);
  EXPECT_TRUE(result.stats.completed);
  EXPECT_GE(result.stats.substeps, static_cast<long>(std::ceil(0.002 / (0.8 * limit))) - 1);
}

TEST(Scene, KeyframesPassThroughTheirPositionsSmoothly) {
  auto s = minimal();
  s["controls"][0] = nlohmann::json::parse(R"({"node": 0, "kind": "keyframes", "keyframes": [
      {"t": 0.0, "position": [0, 0, 0]}, {"t": 0.1, "position": [0.01, 0, 0]}, {"t": 0.3, "position": [0.01, 0.02, 0]}]})");
  const auto scene = parse_scene(s, "scene.json");
  std::vector<physics::ControlNode> c;
  engine::controls_at(scene, scene.initial, 0.1, c);
  EXPECT_NEAR((c[0].position - physics::Vec3(0.01, 0, 0)).norm(), 0, 1e-15);
  // C1 at a keyframe: one-sided velocities agree.
  const double h = 1e-6;
  std::vector<physics::ControlNode> before, at, after;
  engine::controls_at(scene, scene.initial, 0.1 - h, before);
  engine::controls_at(scene, scene.initial, 0.1, at);
  engine::controls_at(scene, scene.initial, 0.1 + h, after);
  const physics::Vec3 left = (at[0].position - before[0].position) / h, right = (after[0].position - at[0].position) / h;
  EXPECT_LT((left - right).norm(), 1e-3 * left.norm());
  engine::controls_at(scene, scene.initial, 1.0, c);
  EXPECT_NEAR((c[0].position - physics::Vec3(0.01, 0.02, 0)).norm(), 0, 1e-15);
}

TEST(Scene, BundledScenesLoadAndRun) {
  for (const char* name : {"hanging-thread", "catenary", "pulled-end", "overhand-tighten"}) {
    const std::string path = std::string(LAPKNOT_SOURCE_DIR) + "/data/scenes/" + name + ".json";
    engine::Scene scene = engine::load_scene(path);
    scene.duration = 0.05;  // a short run: the full scenes are exercised by `lapknot simulate`
    const auto result = engine::run_scene(scene);
    EXPECT_TRUE(result.stats.completed) << name;
    EXPECT_GE(result.frames.size(), 2u) << name;
    EXPECT_LT(result.stats.max_strain, 0.01) << name;
    const auto json = engine::to_json(result, scene);
    EXPECT_EQ(json["frames"].back()["points"].size(), static_cast<std::size_t>(scene.model.node_count));
  }
}

TEST(Scene, SameSceneSameResult) {
  const std::string path = std::string(LAPKNOT_SOURCE_DIR) + "/data/scenes/overhand-tighten.json";
  engine::Scene scene = engine::load_scene(path);
  scene.duration = 0.03;
  const auto a = engine::to_json(engine::run_scene(scene), scene)["frames"].dump();
  const auto b = engine::to_json(engine::run_scene(scene), scene)["frames"].dump();
  EXPECT_EQ(a, b);
}
