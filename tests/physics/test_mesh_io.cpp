// The OBJ / STL loaders: the same box from both formats, and bad files named by their line.
#include <gtest/gtest.h>

#include <fstream>

#include "lapknot/common/error.hpp"
#include "lapknot/physics/mesh_io.hpp"

using namespace lapknot::physics;

namespace {
std::string sample_mesh(const char* name) { return std::string(LAPKNOT_SOURCE_DIR) + "/data/meshes/" + name; }

std::string mesh_load_error(const std::string& text, const char* suffix) {
  const std::string path = ::testing::TempDir() + "bad_mesh" + suffix;
  std::ofstream(path) << text;
  try {
    load_mesh(path);
  } catch (const lapknot::InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(MeshIo, ObjAndStlLoadTheSameBox) {
  const TriangleMesh obj = load_mesh(sample_mesh("pad-box.obj"), 1e-3);
  const TriangleMesh stl = load_mesh(sample_mesh("pad-box.stl"), 1e-3);
  EXPECT_EQ(obj.triangles.size(), 12u);  // six quads fanned
  EXPECT_EQ(stl.triangles.size(), 12u);
  for (const TriangleMesh* m : {&obj, &stl}) {
    EXPECT_NEAR((m->lower() - Vec3(-0.03, -0.015, -0.01)).norm(), 0, 1e-15);
    EXPECT_NEAR((m->upper() - Vec3(0.03, 0.015, 0)).norm(), 0, 1e-15);
    // Closed and outward: the signed volume is the box's.
    double volume = 0;
    for (const auto& t : m->triangles) volume += m->vertices[t[0]].dot(m->vertices[t[1]].cross(m->vertices[t[2]])) / 6;
    EXPECT_NEAR(volume, 0.06 * 0.03 * 0.01, 1e-12);
  }
}

TEST(MeshIo, BadMeshFilesNameTheLine) {
  EXPECT_NE(mesh_load_error("v 0 0 0\nv 1 0 0\nf 1 2 7\n", ".obj").find("line 3"), std::string::npos);
  EXPECT_NE(mesh_load_error("v 0 0\n", ".obj").find("line 1"), std::string::npos);
  EXPECT_NE(mesh_load_error("solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n endloop\n", ".stl").find("line 6"),
            std::string::npos);
  EXPECT_NE(mesh_load_error("v 0 0 0\n", ".ply").find(".obj or .stl"), std::string::npos);
  EXPECT_NE(mesh_load_error("# nothing\n", ".obj").find("no triangles"), std::string::npos);
}
