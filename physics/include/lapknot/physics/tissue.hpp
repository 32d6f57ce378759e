#pragma once
// The tissue pad (FLS Penrose-drain style): a block fixed to a base, with a slit and two target
// marks on its top face, given as an axis-aligned box or as a closed triangle mesh (OBJ or STL,
// read by mesh_io.hpp).
#include <string>
#include <vector>

#include "lapknot/physics/mesh_io.hpp"
#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

struct PadDefinition {
  Vec3 centre = Vec3(0, 0, -0.005);   // m, centre of the box (a mesh's own coordinates are world)
  Vec3 size = Vec3(0.06, 0.03, 0.01); // m, box extents along x, y, z
  std::string mesh_file;              // non-empty: contact against this mesh instead of the box
  double mesh_scale = 1;
  std::vector<Vec3> marks;            // m, target marks on the top face
  // The slit: a cut in the top face between slit_start and slit_end (equal: no slit). It has no
  // faces of its own (the pad is rigid); its edges gape by slit_opening and a stitch across it
  // closes them as its tension rises, linearly, shut at slit_closing_force (Environment::pad()).
  Vec3 slit_start = Vec3::Zero(), slit_end = Vec3::Zero();
  double slit_opening = 2e-3;         // m, gap of the edges at the stitch with no tension across
  double slit_closing_force = 1.0;    // N, stitch tension across the slit that closes it
  double avulsion_force = 8;          // N: pulled harder than this, the pad comes off its base
};

// Signed distance from p to an axis-aligned box (negative inside) and the outward unit normal of
// the nearest face (inside) or the direction from the nearest surface point (outside).
struct BoxDistance {
  double distance = 0;
  Vec3 normal = Vec3::UnitZ();
};
BoxDistance box_distance(const Vec3& centre, const Vec3& size, const Vec3& p);
bool inside_box(const Vec3& centre, const Vec3& size, const Vec3& p);
// First point where the segment a -> b crosses the box surface, and that face's outward normal;
// false when it does not cross.
bool segment_crosses_box(const Vec3& centre, const Vec3& size, const Vec3& a, const Vec3& b, Vec3& point, Vec3& normal);

}  // namespace lapknot::physics
