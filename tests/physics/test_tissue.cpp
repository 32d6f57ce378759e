// Tissue pad geometry: box distances, segment crossings, and a mesh pad against the box (the
// loaders themselves: test_mesh_io.cpp).
#include <gtest/gtest.h>

#include <string>

#include "lapknot/physics/environment.hpp"
#include "lapknot/physics/tissue.hpp"

using namespace lapknot::physics;

namespace {
const Vec3 kCentre(0, 0, -0.005), kSize(0.06, 0.03, 0.01);
std::string mesh_path(const char* name) { return std::string(LAPKNOT_SOURCE_DIR) + "/data/meshes/" + name; }
}  // namespace

TEST(Tissue, BoxDistanceInsideAndOutside) {
  auto above = box_distance(kCentre, kSize, Vec3(0.01, 0, 0.002));
  EXPECT_NEAR(above.distance, 0.002, 1e-15);
  EXPECT_EQ(above.normal, Vec3::UnitZ());
  auto corner = box_distance(kCentre, kSize, Vec3(0.033, 0.019, 0.0));
  EXPECT_NEAR(corner.distance, 0.005, 1e-12);  // 3-4-5 off the vertical edge
  auto inside = box_distance(kCentre, kSize, Vec3(0.0, 0.014, -0.005));
  EXPECT_NEAR(inside.distance, -0.001, 1e-15);  // nearest face: y = +15 mm
  EXPECT_EQ(inside.normal, Vec3::UnitY());
}

TEST(Tissue, SegmentCrossingPoint) {
  Vec3 point, normal;
  ASSERT_TRUE(segment_crosses_box(kCentre, kSize, Vec3(0.01, 0, 0.003), Vec3(0.01, 0, -0.001), point, normal));
  EXPECT_NEAR((point - Vec3(0.01, 0, 0)).norm(), 0, 1e-15);
  EXPECT_EQ(normal, Vec3::UnitZ());
  ASSERT_TRUE(segment_crosses_box(kCentre, kSize, Vec3(0.029, 0, -0.002), Vec3(0.031, 0, -0.004), point, normal));
  EXPECT_NEAR(point.x(), 0.03, 1e-15);  // leaving through the +x face
  EXPECT_EQ(normal, Vec3::UnitX());
  EXPECT_FALSE(segment_crosses_box(kCentre, kSize, Vec3(0, 0, 0.001), Vec3(0.01, 0, 0.002), point, normal));
}

TEST(Tissue, MeshPadHoldsTheThreadLikeTheBox) {
  // The same thread dropped on the box pad and on the OBJ of that box rests at the same height.
  ThreadMaterial material;
  material.node_count = 21;
  material.length = 0.025;
  ThreadModel model = make_model(material);
  model.terms.self_contact = model.terms.contact_projection = model.terms.twist = model.terms.twist_coupling = false;
  double rest[2];
  for (int variant = 0; variant < 2; ++variant) {
    EnvironmentDefinition def;
    def.pad = PadDefinition{};
    if (variant == 1) {
      def.pad->mesh_file = mesh_path("pad-box.obj");
      def.pad->mesh_scale = 1e-3;
    }
    Environment env(def, model);
    ThreadState s = make_straight_state(model, Vec3(-0.0125, 0, 0.002), Vec3::UnitX());
    Simulator sim(model);
    for (int k = 0; k < 400; ++k) ASSERT_EQ(env.step(sim, s, {}, 1e-3).status, StepStatus::Ok);
    rest[variant] = s.position[10].z();
  }
  EXPECT_NEAR(rest[0], model.diameter, 0.02e-3);  // radius + one-radius skin
  EXPECT_NEAR(rest[1], rest[0], 1e-6);
}
