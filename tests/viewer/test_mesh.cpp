#include "lapknot/viewer/mesh.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace lapknot::viewer {
namespace {

std::vector<Eigen::Vector3d> helix(int points) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k < points; ++k) {
    const double t = 0.1 * k;
    p.emplace_back(0.01 * std::cos(t), 0.01 * std::sin(t), 0.002 * t);
  }
  return p;
}

Eigen::Vector3d as_vector(const float v[3]) { return Eigen::Vector3d(v[0], v[1], v[2]); }

TEST(Mesh, TubeHasOneRingPerPointPlusCaps) {
  Mesh mesh;
  const auto path = helix(50);
  const int sides = 8;
  const std::size_t added = append_tube(mesh, path, 1e-3, sides, {});
  // 50 rings of 8, plus a centre and 8 rim vertices per cap.
  EXPECT_EQ(added, 50u * sides + 2 * (1 + sides));
  // 49 segments x 8 quads x 2 triangles, plus 8 triangles per cap.
  EXPECT_EQ(mesh.indices.size(), 3u * (49 * sides * 2 + 2 * sides));
  for (auto index : mesh.indices) EXPECT_LT(index, mesh.vertices.size());
}

TEST(Mesh, TubeVerticesLieAtTheRadiusWithOutwardUnitNormals) {
  Mesh mesh;
  const auto path = helix(60);
  const double radius = 7e-4;
  const int sides = 12;
  append_tube(mesh, path, radius, sides, {}, false);
  const auto tangents = polyline_tangents(path);
  for (std::size_t ring = 0; ring < path.size(); ++ring) {
    for (int s = 0; s < sides; ++s) {
      const MeshVertex& v = mesh.vertices[ring * sides + s];
      const Eigen::Vector3d offset = as_vector(v.position) - path[ring], normal = as_vector(v.normal);
      // Float storage: positions of ~1 cm carry ~1e-9 m of rounding, normals ~1e-7.
      EXPECT_NEAR(offset.norm(), radius, 1e-8);
      EXPECT_NEAR(normal.norm(), 1.0, 1e-6);
      EXPECT_NEAR(normal.dot(tangents[ring]), 0.0, 1e-6);
      EXPECT_NEAR(normal.dot(offset.normalized()), 1.0, 1e-5);  // points away from the axis
    }
  }
}

TEST(Mesh, TubeTrianglesFaceOutwards) {
  Mesh mesh;
  append_tube(mesh, helix(20), 1e-3, 8, {}, true);
  for (std::size_t k = 0; k < mesh.indices.size(); k += 3) {
    const MeshVertex &a = mesh.vertices[mesh.indices[k]], &b = mesh.vertices[mesh.indices[k + 1]],
                     &c = mesh.vertices[mesh.indices[k + 2]];
    const Eigen::Vector3d face = (as_vector(b.position) - as_vector(a.position))
                                     .cross(as_vector(c.position) - as_vector(a.position));
    const Eigen::Vector3d normals = as_vector(a.normal) + as_vector(b.normal) + as_vector(c.normal);
    EXPECT_GT(face.dot(normals), 0.0) << "triangle " << k / 3;
  }
}

TEST(Mesh, ParallelTransportFramesDoNotTwistOnAStraightLine) {
  std::vector<Eigen::Vector3d> line;
  for (int k = 0; k < 30; ++k) line.emplace_back(0.001 * k, 0, 0);
  const auto normals = parallel_transport_normals(polyline_tangents(line));
  for (const auto& n : normals) EXPECT_NEAR((n - normals.front()).norm(), 0.0, 1e-12);
}

TEST(Mesh, ParallelTransportFramesTurnSmoothlyAlongACurve) {
  const auto path = helix(200);
  const auto tangents = polyline_tangents(path);
  const auto normals = parallel_transport_normals(tangents);
  for (std::size_t k = 1; k < normals.size(); ++k) {
    // Consecutive tangents differ by ~0.1 rad here; a transported normal turns by no more than
    // its tangent does, so a flip (a Frenet frame's failure) would show as a dot product near -1.
    const double tangent_turn = std::acos(std::clamp(tangents[k].dot(tangents[k - 1]), -1.0, 1.0));
    const double normal_turn = std::acos(std::clamp(normals[k].dot(normals[k - 1]), -1.0, 1.0));
    EXPECT_LE(normal_turn, tangent_turn + 1e-9);
  }
}

TEST(Mesh, DuplicatePointsKeepATangent) {
  const std::vector<Eigen::Vector3d> path = {{0, 0, 0}, {0, 0, 0}, {1, 0, 0}, {1, 0, 0}};
  for (const auto& t : polyline_tangents(path)) EXPECT_NEAR((t - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
}

TEST(Mesh, TooShortPathsAddNothing) {
  Mesh mesh;
  EXPECT_EQ(append_tube(mesh, {}, 1e-3, 8, {}), 0u);
  EXPECT_EQ(append_tube(mesh, {Eigen::Vector3d::Zero()}, 1e-3, 8, {}), 0u);
  EXPECT_TRUE(mesh.vertices.empty());
}

TEST(Mesh, BoxFacesCoverTheExtentsWithOutwardNormals) {
  Mesh mesh;
  const Eigen::Vector3d centre(0.01, -0.02, 0.005), size(0.06, 0.03, 0.01);
  EXPECT_EQ(append_box(mesh, centre, size, {}), 24u);
  Eigen::Vector3d low = Eigen::Vector3d::Constant(1e9), high = -low;
  for (const auto& v : mesh.vertices) {
    const Eigen::Vector3d p = as_vector(v.position), n = as_vector(v.normal);
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
    // Each vertex sits on the face its normal names.
    const int axis = std::abs(n.x()) > 0.5 ? 0 : std::abs(n.y()) > 0.5 ? 1 : 2;
    EXPECT_NEAR(p[axis], centre[axis] + n[axis] * size[axis] / 2, 1e-7);
  }
  EXPECT_NEAR((low - (centre - size / 2)).norm(), 0.0, 1e-7);
  EXPECT_NEAR((high - (centre + size / 2)).norm(), 0.0, 1e-7);
  for (std::size_t k = 0; k < mesh.indices.size(); k += 3) {
    const auto& a = mesh.vertices[mesh.indices[k]];
    const Eigen::Vector3d face =
        (as_vector(mesh.vertices[mesh.indices[k + 1]].position) - as_vector(a.position))
            .cross(as_vector(mesh.vertices[mesh.indices[k + 2]].position) - as_vector(a.position));
    EXPECT_GT(face.dot(as_vector(a.normal)), 0.0);
  }
}

TEST(Mesh, ClearKeepsCapacity) {
  Mesh mesh;
  append_tube(mesh, helix(100), 1e-3, 8, {});
  const auto capacity = mesh.vertices.capacity();
  mesh.clear();
  EXPECT_TRUE(mesh.vertices.empty());
  EXPECT_EQ(mesh.vertices.capacity(), capacity);
}

}  // namespace
}  // namespace lapknot::viewer
