#pragma once
// Turns a Snapshot into triangles (GL-free): thread, needle, instruments, tissue pad.
//
// Sizes are the real ones except the thread, which at 0.2..0.35 mm is 1-3 pixels wide from a
// laparoscope's distance; its tube radius is thread_diameter/2 times kThreadVisibilityScale so
// crossings and loops read clearly. Jaws open in the tool's x-z plane (hw::tool_rotation_D, the
// same roll convention as the devices), up to kJawMaxHalfAngle each side.
#include "lapknot/engine/snapshot.hpp"
#include "lapknot/viewer/mesh.hpp"

namespace lapknot::viewer {

inline constexpr double kThreadVisibilityScale = 2.5;
inline constexpr double kJawMaxHalfAngle = 0.5;  // rad (~29 degrees) at jaw_opening = 1

struct ScenePalette {
  Colour thread{0.20f, 0.35f, 0.95f};  // blue, like dyed polypropylene: reads against tissue
  Colour needle{0.80f, 0.80f, 0.85f};
  Colour shaft{0.15f, 0.15f, 0.17f};
  Colour jaw{0.55f, 0.55f, 0.60f};
  Colour pad{0.85f, 0.55f, 0.50f};
  Colour mark{0.10f, 0.60f, 0.20f};
  Colour slit{0.25f, 0.05f, 0.05f};
};

struct SceneMeshOptions {
  int thread_sides = 8;      // enough for a round silhouette at the visibility scale
  double thread_radius_scale = kThreadVisibilityScale;  // 1 for true size (close-ups)
  int instrument_sides = 16;
  ScenePalette palette;
};

// Clears `mesh` and fills it with the snapshot's geometry. Absent parts (present == false, empty
// thread) add nothing.
void build_scene_mesh(const engine::Snapshot& snapshot, Mesh& mesh, const SceneMeshOptions& options = {});

// A Snapshot holding only a thread along `points` (used to picture RESULT.json frames).
engine::Snapshot snapshot_from_points(const std::vector<Eigen::Vector3d>& points, double diameter);

}  // namespace lapknot::viewer
