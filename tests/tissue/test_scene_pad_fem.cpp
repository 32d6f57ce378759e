// The scene hook of the deformable pad (engine/src/scene_pad_fem.cpp): "environment.pad.deformable"
// read strictly, placed on the rigid pad's slit, bad values refused naming the JSON path.
#include <gtest/gtest.h>

#include "lapknot/common/error.hpp"
#include "lapknot/engine/json_reader.hpp"
#include "lapknot/engine/scene.hpp"
#include "lapknot/physics/pad_fem.hpp"

using namespace lapknot;
using namespace lapknot::engine;

namespace {

nlohmann::json knot_tying_with(const nlohmann::json& deformable) {
  nlohmann::json document = Reader::parse_file(std::string(LAPKNOT_SOURCE_DIR) + "/data/scenes/knot-tying.json");
  document["environment"]["pad"]["deformable"] = deformable;
  return document;
}

// The deformable block `deformable` makes the scene fail with an error containing `expected`.
void expect_refused(const nlohmann::json& deformable, const std::string& expected) {
  const nlohmann::json document = knot_tying_with(deformable);
  EXPECT_THROW(
      {
        try {
          parse_scene(document, "test.json");
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
          throw;
        }
      },
      InputError)
      << deformable.dump();
}

}  // namespace

TEST(ScenePadFem, DeformableBlockSitsOnTheSlitAndBuilds) {
  const Scene plain = parse_scene(knot_tying_with(nlohmann::json::object()), "test.json");
  ASSERT_TRUE(plain.deformable_pad.has_value());
  const physics::PadDefinition& pad = *plain.environment->pad;
  const physics::PadFemDefinition& d = *plain.deformable_pad;
  EXPECT_NEAR(d.slit_length, (pad.slit_end - pad.slit_start).norm(), 1e-12);
  EXPECT_NEAR(d.slit_opening, pad.slit_opening, 0);
  EXPECT_NEAR(d.thickness, pad.size.z(), 1e-15);
  EXPECT_NEAR(d.slit_centre.z(), pad.centre.z() + 0.5 * pad.size.z(), 1e-15);
  const physics::PadFemModel model = physics::make_pad_fem_model(d);
  const physics::PadFemState state = physics::make_pad_fem_state(model);
  EXPECT_NEAR(physics::slit_gap_mm(model, state, d.slit_centre), 1000 * pad.slit_opening, 1e-9);
  // Values given are taken.
  const Scene soft = parse_scene(knot_tying_with({{"material", {{"young_modulus", 40e3}}}, {"solver", "conjugate_gradient"}}), "test.json");
  EXPECT_EQ(soft.deformable_pad->material.young_modulus, 40e3);
  EXPECT_EQ(soft.deformable_pad->solver, physics::PadSolver::conjugate_gradient);
}

TEST(ScenePadFem, ScenesWithoutItHaveNone) {
  nlohmann::json document = Reader::parse_file(std::string(LAPKNOT_SOURCE_DIR) + "/data/scenes/knot-tying.json");
  EXPECT_FALSE(parse_scene(document, "test.json").deformable_pad.has_value());
}

TEST(ScenePadFem, BadValuesAreRefusedNamingTheFieldAndRange) {
  expect_refused({{"material", {{"poisson_ratio", 0.5}}}},
                 "test.json: environment.pad.deformable.material.poisson_ratio: must be in (0, 0.5)");
  expect_refused({{"material", {{"young_modulus", -1}}}}, "environment.pad.deformable.material.young_modulus: must be > 0 Pa");
  expect_refused({{"stiffness", 1}}, "environment.pad.deformable");
  expect_refused({{"half_width", 0.5}}, "must lie within the pad's top face");
  expect_refused({{"cell_size", 0.0015}, {"half_width", 0.0015}}, "environment.pad: slit_opening must be below");
  expect_refused({{"solver", "lu"}}, "environment.pad.deformable.solver");
}
