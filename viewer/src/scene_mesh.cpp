#include "lapknot/viewer/scene_mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "lapknot/hw/device.hpp"

namespace lapknot::viewer {
namespace {

void append_instrument(Mesh& mesh, const engine::InstrumentView& tool, const SceneMeshOptions& options) {
  const auto& palette = options.palette;
  if ((tool.tip - tool.pivot).squaredNorm() > 0)
    append_cylinder(mesh, tool.pivot, tool.tip, tool.shaft_radius, options.instrument_sides, palette.shaft);
  // Tool frame from the device convention: column 0 is the jaw-opening direction after roll.
  const Eigen::Vector3d direction = tool.direction.normalized();
  const Eigen::Matrix3d R = hw::tool_rotation_D(direction, tool.roll);
  const Eigen::Vector3d opening_axis = R.col(0);
  const double half_angle = kJawMaxHalfAngle * std::clamp(tool.jaw_opening, 0.0, 1.0);
  for (int side = -1; side <= 1; side += 2) {
    // Each jaw starts a little off the axis so that closed jaws are two visible halves.
    const Eigen::Vector3d jaw_direction =
        std::cos(half_angle) * direction + side * std::sin(half_angle) * opening_axis;
    const Eigen::Vector3d base = tool.tip + side * 0.4 * tool.shaft_radius * opening_axis;
    append_cylinder(mesh, base, base + tool.jaw_length * jaw_direction, 0.45 * tool.shaft_radius,
                    options.instrument_sides / 2, palette.jaw);
  }
}

void append_pad(Mesh& mesh, const engine::PadView& pad, const SceneMeshOptions& options) {
  const auto& palette = options.palette;
  append_box(mesh, pad.centre, pad.size, palette.pad);
  // Marks and slit sit just above the top face so the depth test never hides them.
  const double lift = 2e-4;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const double top = pad.centre.z() + pad.size.z() / 2 + lift;
  for (const auto& mark : pad.marks)
    append_disc(mesh, Eigen::Vector3d(mark.x(), mark.y(), top), up, 1.5e-3, 16, palette.mark);
  const Eigen::Vector3d a(pad.slit_start.x(), pad.slit_start.y(), top), b(pad.slit_end.x(), pad.slit_end.y(), top);
  if ((b - a).squaredNorm() > 0) {
    // A thin dark box along the slit, 0.8 mm wide.
    const Eigen::Vector3d along = (b - a).normalized(), across = up.cross(along);
    const double half_width = 4e-4;
    const auto base = std::uint32_t(mesh.vertices.size());
    const Eigen::Vector3d corners[4] = {a - half_width * across, b - half_width * across, b + half_width * across,
                                        a + half_width * across};
    for (const Eigen::Vector3d& p : corners)
      mesh.vertices.push_back({{float(p.x()), float(p.y()), float(p.z())}, {0, 0, 1},
                               {palette.slit.r, palette.slit.g, palette.slit.b}});
    for (std::uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) mesh.indices.push_back(base + k);
  }
}

}  // namespace

void build_scene_mesh(const engine::Snapshot& snapshot, Mesh& mesh, const SceneMeshOptions& options) {
  mesh.clear();
  if (snapshot.pad.present) append_pad(mesh, snapshot.pad, options);
  // One tube per piece: a broken suture shows its two ends.
  std::size_t first = 0;
  auto piece = [&](std::size_t last) {
    const std::vector<Eigen::Vector3d> points(snapshot.thread.begin() + static_cast<std::ptrdiff_t>(first),
                                              snapshot.thread.begin() + static_cast<std::ptrdiff_t>(last) + 1);
    append_tube(mesh, points, snapshot.thread_diameter / 2 * options.thread_radius_scale, options.thread_sides,
                options.palette.thread);
  };
  if (snapshot.thread_parted.empty()) {
    append_tube(mesh, snapshot.thread, snapshot.thread_diameter / 2 * options.thread_radius_scale, options.thread_sides,
                options.palette.thread);
  } else {
    for (const int link : snapshot.thread_parted) {
      if (link < 0 || static_cast<std::size_t>(link) + 1 >= snapshot.thread.size()) continue;
      piece(static_cast<std::size_t>(link));
      first = static_cast<std::size_t>(link) + 1;
    }
    if (first < snapshot.thread.size()) piece(snapshot.thread.size() - 1);
  }
  if (snapshot.needle.present)
    append_tube(mesh, snapshot.needle.arc, snapshot.needle.wire_diameter / 2, options.thread_sides,
                options.palette.needle);
  for (const auto& tool : snapshot.instruments)
    if (tool.present) append_instrument(mesh, tool, options);
}

engine::Snapshot snapshot_from_points(const std::vector<Eigen::Vector3d>& points, double diameter) {
  engine::Snapshot snapshot;
  snapshot.thread = points;
  snapshot.thread_diameter = diameter;
  return snapshot;
}

}  // namespace lapknot::viewer
