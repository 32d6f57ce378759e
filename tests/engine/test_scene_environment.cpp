// The "environment" section of scenes, and the bundled knot-tying scene running with it.
#include <gtest/gtest.h>

#include "lapknot/common/error.hpp"
#include "lapknot/engine/json_reader.hpp"
#include "lapknot/engine/scene.hpp"

using namespace lapknot;
using namespace lapknot::engine;

namespace {

std::string scene_path(const std::string& name) { return std::string(LAPKNOT_SOURCE_DIR) + "/data/scenes/" + name + ".json"; }

nlohmann::json knot_tying_json() { return Reader::parse_file(scene_path("knot-tying")); }

std::string error_of(const nlohmann::json& document) {
  try {
    parse_scene(document, "test.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SceneEnvironment, ScenesWithoutItHaveNone) {
  EXPECT_FALSE(load_scene(scene_path("hanging-thread")).environment.has_value());
}

TEST(SceneEnvironment, KnotTyingSceneIsThreadedAndRuns) {
  const Scene scene = load_scene(scene_path("knot-tying"));
  ASSERT_TRUE(scene.environment.has_value());
  const physics::EnvironmentDefinition& def = *scene.environment;
  ASSERT_EQ(def.instruments.size(), 2u);
  EXPECT_EQ(def.needle_start.held_by, 1);
  ASSERT_EQ(def.stitch.size(), 2u);
  ASSERT_TRUE(def.pad.has_value());
  ASSERT_EQ(def.pad->marks.size(), 2u);
  EXPECT_TRUE(scene.controls.empty());  // both tails free: node 0 is on the needle
  physics::Environment env(def, scene.model);
  // The punctures are at the marks.
  for (const physics::Puncture& p : env.punctures()) EXPECT_LT(p.mark_distance_mm, 1e-6);
  physics::ThreadState s = scene.initial;
  physics::Simulator sim(scene.model, scene.options);
  for (int k = 0; k < 300; ++k) ASSERT_EQ(env.step(sim, s, {}, scene.dt).status, physics::StepStatus::Ok) << k;
  EXPECT_EQ(env.needle_holder(), 1);
  EXPECT_NEAR((s.position[0] - env.needle_swage()).norm(), 0, 1e-9);
  // Still through both punctures: some link crosses the top face within 0.5 mm of each mark (the
  // ring is the needle's wire, 0.2 mm in radius, and the thread meets the face at a slant).
  for (const physics::Vec3& mark : def.pad->marks) {
    double best = 1;
    for (int i = 0; i + 1 < s.node_count(); ++i) {
      const double za = s.position[i].z(), zb = s.position[i + 1].z();
      if (za * zb > 0 || za == zb) continue;
      const physics::Vec3 p = s.position[i] + (za / (za - zb)) * (s.position[i + 1] - s.position[i]);
      best = std::min(best, (p - mark).norm());
    }
    EXPECT_LT(best, 0.5e-3);
  }
  EXPECT_FALSE(env.pad().avulsed);
}

TEST(SceneEnvironment, BadSectionsNameTheField) {
  nlohmann::json doc = knot_tying_json();
  doc["environment"]["needle"]["position"] = {0.0, 0.0, 0.05};
  EXPECT_NE(error_of(doc).find("environment.needle.position"), std::string::npos) << error_of(doc);
  EXPECT_NE(error_of(doc).find("swage"), std::string::npos);

  doc = knot_tying_json();
  doc["environment"]["pad"]["mesh"] = "pad.obj";
  EXPECT_NE(error_of(doc).find("exactly one of"), std::string::npos) << error_of(doc);

  doc = knot_tying_json();
  doc["environment"]["needle"]["held_by"] = "middle";
  EXPECT_NE(error_of(doc).find("names no instrument"), std::string::npos) << error_of(doc);

  doc = knot_tying_json();
  doc["environment"]["instruments"][0]["jaw_opening"] = 1.5;
  EXPECT_NE(error_of(doc).find("environment.instruments[0].jaw_opening"), std::string::npos) << error_of(doc);

  doc = knot_tying_json();
  doc["environment"]["needle"]["type"] = "5/8";
  EXPECT_NE(error_of(doc).find("3/8"), std::string::npos) << error_of(doc);

  doc = knot_tying_json();
  doc["environment"]["gravity_well"] = 1;
  EXPECT_NE(error_of(doc).find("gravity_well"), std::string::npos) << error_of(doc);
}
