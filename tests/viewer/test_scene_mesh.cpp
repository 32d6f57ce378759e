#include "lapknot/viewer/scene_mesh.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace lapknot::viewer {
namespace {

bool has_colour(const Mesh& mesh, Colour c) {
  for (const auto& v : mesh.vertices)
    if (v.colour[0] == c.r && v.colour[1] == c.g && v.colour[2] == c.b) return true;
  return false;
}

TEST(SceneMesh, ThreadTubeUsesTheScaledRadius) {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 10; ++k) points.emplace_back(0.001 * k, 0, 0);
  Mesh mesh;
  SceneMeshOptions options;
  build_scene_mesh(snapshot_from_points(points, 0.4e-3), mesh, options);
  ASSERT_EQ(mesh.vertices.size(), 10u * options.thread_sides + 2 * (1 + options.thread_sides));
  const double radius = 0.2e-3 * kThreadVisibilityScale;
  const auto& v = mesh.vertices[3 * options.thread_sides];  // a ring vertex of node 3
  EXPECT_NEAR(Eigen::Vector2d(v.position[1], v.position[2]).norm(), radius, 1e-8);
}

TEST(SceneMesh, APartedThreadIsTwoTubesWithNoTriangleAcrossTheCut) {
  // Ten nodes along x, link 4 parted (nodes 0-4 and 5-9): two capped tubes of five rings each, and
  // no triangle joins a vertex left of the cut (x <= 4 mm) to one right of it (x >= 5 mm).
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 10; ++k) points.emplace_back(0.001 * k, 0, 0);
  engine::Snapshot snapshot = snapshot_from_points(points, 0.4e-3);
  snapshot.thread_parted = {4};
  Mesh mesh;
  SceneMeshOptions options;
  build_scene_mesh(snapshot, mesh, options);
  ASSERT_EQ(mesh.vertices.size(), 2 * (5u * options.thread_sides + 2 * (1 + options.thread_sides)));
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    bool left = false, right = false;
    for (std::size_t k = t; k < t + 3; ++k) {
      const double x = mesh.vertices[mesh.indices[k]].position[0];
      left = left || x < 0.0045;
      right = right || x > 0.0045;
    }
    EXPECT_FALSE(left && right) << "triangle " << t / 3 << " spans the cut";
  }
}

TEST(SceneMesh, AbsentPartsAddNothingAndPresentPartsShowInTheirColours) {
  Mesh mesh;
  const ScenePalette palette;
  build_scene_mesh(engine::Snapshot{}, mesh);
  EXPECT_TRUE(mesh.vertices.empty());

  engine::Snapshot s;
  s.pad.present = true;
  s.pad.marks = {{-0.01, 0, 0}, {0.01, 0, 0}};
  s.pad.slit_start = {-0.02, 0.005, 0};
  s.pad.slit_end = {0.02, 0.005, 0};
  s.needle.present = true;
  s.needle.arc = {{0, 0, 0.01}, {0.005, 0, 0.012}, {0.01, 0, 0.01}};
  s.instruments[1].present = true;
  s.instruments[1].pivot = {0.05, 0, 0.1};
  s.instruments[1].tip = {0.01, 0, 0.01};
  s.instruments[1].direction = (s.instruments[1].tip - s.instruments[1].pivot).normalized();
  build_scene_mesh(s, mesh);
  for (Colour c : {palette.pad, palette.mark, palette.slit, palette.needle, palette.shaft, palette.jaw})
    EXPECT_TRUE(has_colour(mesh, c));
  EXPECT_FALSE(has_colour(mesh, palette.thread));
  for (auto index : mesh.indices) ASSERT_LT(index, mesh.vertices.size());
}

TEST(SceneMesh, RebuildingTheSameSceneReusesItsBuffers) {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 200; ++k) points.emplace_back(0.001 * k, 0.002 * std::sin(0.1 * k), 0);
  const engine::Snapshot s = snapshot_from_points(points, 0.3e-3);
  Mesh mesh;
  build_scene_mesh(s, mesh);
  const auto* vertices = mesh.vertices.data();
  const auto* indices = mesh.indices.data();
  const auto* tangents = mesh.tangent_scratch.data();
  const std::size_t count = mesh.vertices.size();
  build_scene_mesh(s, mesh);
  EXPECT_EQ(mesh.vertices.size(), count);
  EXPECT_EQ(mesh.vertices.data(), vertices);  // no reallocation: warm-up happened on the first build
  EXPECT_EQ(mesh.indices.data(), indices);
  EXPECT_EQ(mesh.tangent_scratch.data(), tangents);
}

double jaw_tip_separation(double opening) {
  engine::Snapshot s;
  auto& tool = s.instruments[0];
  tool.present = true;
  tool.pivot = {0, 0, 0.1};
  tool.tip = {0, 0, 0};
  tool.direction = {0, 0, -1};
  tool.jaw_opening = opening;
  Mesh mesh;
  SceneMeshOptions options;
  build_scene_mesh(s, mesh, options);
  // The jaw vertices are the only ones below the tip; their spread across the axis grows with
  // the opening angle.
  double low = 0, high = 0;
  for (const auto& v : mesh.vertices) {
    if (v.position[2] > -0.5 * tool.jaw_length) continue;
    const Eigen::Vector2d across(v.position[0], v.position[1]);
    low = std::min(low, double(across.x()));
    high = std::max(high, double(across.x()));
  }
  return high - low;
}

TEST(SceneMesh, JawsSpreadWithTheOpening) {
  const double closed = jaw_tip_separation(0), open = jaw_tip_separation(1);
  const engine::InstrumentView tool;
  // Fully open, each jaw tip lies jaw_length * sin(kJawMaxHalfAngle) off the axis.
  EXPECT_GT(open - closed, 1.5 * tool.jaw_length * std::sin(kJawMaxHalfAngle));
  EXPECT_LT(closed, 4 * tool.shaft_radius);
}

}  // namespace
}  // namespace lapknot::viewer
