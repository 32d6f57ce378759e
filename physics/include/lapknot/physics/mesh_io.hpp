#pragma once
// Triangle meshes from files: the shape of a pad that is not a box (tissue.hpp), read from an OBJ
// or an STL file.
#include <array>
#include <string>
#include <vector>

#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

struct TriangleMesh {
  std::vector<Vec3> vertices;                 // m
  std::vector<std::array<int, 3>> triangles;  // counter-clockwise seen from outside
  Vec3 lower() const;  // bounding box
  Vec3 upper() const;
};

// Reads an OBJ ("v x y z", "f a b c [d ...]" with optional /vt/vn and negative indices; polygons
// are fanned) or an STL (ASCII or binary) file; scale multiplies the coordinates (0.001 for a file
// in millimetres). Throws lapknot::InputError naming the file and the line (or byte offset).
TriangleMesh load_mesh(const std::string& path, double scale = 1);

}  // namespace lapknot::physics
