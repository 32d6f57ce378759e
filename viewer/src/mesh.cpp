#include "lapknot/viewer/mesh.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace lapknot::viewer {
namespace {

void push_vertex(Mesh& mesh, const Eigen::Vector3d& p, const Eigen::Vector3d& n, Colour c) {
  mesh.vertices.push_back({{float(p.x()), float(p.y()), float(p.z())},
                           {float(n.x()), float(n.y()), float(n.z())},
                           {c.r, c.g, c.b}});
}

void push_triangle(Mesh& mesh, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  mesh.indices.push_back(a);
  mesh.indices.push_back(b);
  mesh.indices.push_back(c);
}

// A fan disc: centre vertex then `sides` rim vertices, all with the same normal. The rim winds
// counter-clockwise about `normal` (u x v = normal).
void append_fan(Mesh& mesh, const Eigen::Vector3d& centre, const Eigen::Vector3d& normal, const Eigen::Vector3d& u,
                double radius, int sides, Colour colour) {
  const Eigen::Vector3d v = normal.cross(u);
  const auto base = std::uint32_t(mesh.vertices.size());
  push_vertex(mesh, centre, normal, colour);
  for (int k = 0; k < sides; ++k) {
    const double angle = 2 * std::numbers::pi * k / sides;
    push_vertex(mesh, centre + radius * (std::cos(angle) * u + std::sin(angle) * v), normal, colour);
  }
  for (int k = 0; k < sides; ++k)
    push_triangle(mesh, base, base + 1 + std::uint32_t(k), base + 1 + std::uint32_t((k + 1) % sides));
}

}  // namespace

Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& v) {
  // Cross with the world axis least aligned with v: never degenerate.
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  if (std::abs(v.y()) < std::abs(v.x()) && std::abs(v.y()) <= std::abs(v.z())) axis = Eigen::Vector3d::UnitY();
  else if (std::abs(v.z()) < std::abs(v.x())) axis = Eigen::Vector3d::UnitZ();
  return v.cross(axis).normalized();
}

void polyline_tangents(const std::vector<Eigen::Vector3d>& path, std::vector<Eigen::Vector3d>& tangents) {
  const std::size_t n = path.size();
  tangents.assign(n, Eigen::Vector3d::UnitX());
  Eigen::Vector3d previous = Eigen::Vector3d::UnitX();
  // First non-degenerate segment direction, so a leading run of duplicates still gets a tangent.
  for (std::size_t k = 1; k < n; ++k) {
    if ((path[k] - path[k - 1]).squaredNorm() > 0) {
      previous = (path[k] - path[k - 1]).normalized();
      break;
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d& ahead = path[std::min(k + 1, n - 1)];
    const Eigen::Vector3d& behind = path[k == 0 ? 0 : k - 1];
    const Eigen::Vector3d d = ahead - behind;
    if (d.squaredNorm() > 1e-30) previous = d.normalized();
    tangents[k] = previous;
  }
}

void parallel_transport_normals(const std::vector<Eigen::Vector3d>& tangents, std::vector<Eigen::Vector3d>& normals) {
  normals.resize(tangents.size());
  if (tangents.empty()) return;
  normals[0] = any_perpendicular(tangents[0]);
  for (std::size_t k = 1; k < tangents.size(); ++k) {
    // Smallest rotation taking tangents[k-1] to tangents[k], applied to the previous normal; then
    // re-orthogonalised so rounding never lets the frame drift off the tangent.
    const Eigen::Quaterniond turn = Eigen::Quaterniond::FromTwoVectors(tangents[k - 1], tangents[k]);
    Eigen::Vector3d n = turn * normals[k - 1];
    n -= n.dot(tangents[k]) * tangents[k];
    normals[k] = n.squaredNorm() > 1e-20 ? n.normalized() : any_perpendicular(tangents[k]);
  }
}

std::size_t append_tube(Mesh& mesh, const std::vector<Eigen::Vector3d>& path, double radius, int sides,
                        Colour colour, bool caps) {
  if (path.size() < 2 || sides < 3) return 0;
  const std::size_t first = mesh.vertices.size();
  auto& tangents = mesh.tangent_scratch;
  auto& normals = mesh.normal_scratch;
  polyline_tangents(path, tangents);
  parallel_transport_normals(tangents, normals);
  const auto ring_base = std::uint32_t(first);
  const auto ring_size = std::uint32_t(sides);
  for (std::size_t k = 0; k < path.size(); ++k) {
    const Eigen::Vector3d binormal = tangents[k].cross(normals[k]);
    for (int s = 0; s < sides; ++s) {
      const double angle = 2 * std::numbers::pi * s / sides;
      const Eigen::Vector3d out = std::cos(angle) * normals[k] + std::sin(angle) * binormal;
      push_vertex(mesh, path[k] + radius * out, out, colour);
    }
  }
  for (std::uint32_t k = 0; k + 1 < path.size(); ++k) {
    for (std::uint32_t s = 0; s < ring_size; ++s) {
      const std::uint32_t a = ring_base + k * ring_size + s, b = ring_base + k * ring_size + (s + 1) % ring_size;
      const std::uint32_t c = a + ring_size, d = b + ring_size;
      // Ring angle grows counter-clockwise about the tangent, so (a, b, d) faces outwards.
      push_triangle(mesh, a, b, d);
      push_triangle(mesh, a, d, c);
    }
  }
  if (caps) {
    append_fan(mesh, path.front(), -tangents.front(), normals.front(), radius, sides, colour);
    append_fan(mesh, path.back(), tangents.back(), normals.back(), radius, sides, colour);
  }
  return mesh.vertices.size() - first;
}

std::size_t append_cylinder(Mesh& mesh, const Eigen::Vector3d& from, const Eigen::Vector3d& to, double radius,
                            int sides, Colour colour) {
  return append_tube(mesh, {from, to}, radius, sides, colour, true);
}

std::size_t append_box(Mesh& mesh, const Eigen::Vector3d& centre, const Eigen::Vector3d& size, Colour colour) {
  const std::size_t first = mesh.vertices.size();
  const Eigen::Vector3d half = size / 2;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = sign;
      // u, v span the face with u x v = n, so the quad winds counter-clockwise seen from outside.
      Eigen::Vector3d u = Eigen::Vector3d::Zero();
      u[(axis + 1) % 3] = 1;
      const Eigen::Vector3d v = n.cross(u);
      const Eigen::Vector3d c = centre + n.cwiseProduct(half);
      const Eigen::Vector3d hu = u * half[(axis + 1) % 3], hv = v * half[(axis + 2) % 3];
      const auto base = std::uint32_t(mesh.vertices.size());
      push_vertex(mesh, c - hu - hv, n, colour);
      push_vertex(mesh, c + hu - hv, n, colour);
      push_vertex(mesh, c + hu + hv, n, colour);
      push_vertex(mesh, c - hu + hv, n, colour);
      push_triangle(mesh, base, base + 1, base + 2);
      push_triangle(mesh, base, base + 2, base + 3);
    }
  }
  return mesh.vertices.size() - first;
}

std::size_t append_disc(Mesh& mesh, const Eigen::Vector3d& centre, const Eigen::Vector3d& normal, double radius,
                        int sides, Colour colour) {
  const std::size_t first = mesh.vertices.size();
  const Eigen::Vector3d n = normal.normalized();
  append_fan(mesh, centre, n, any_perpendicular(n), radius, std::max(sides, 3), colour);
  return mesh.vertices.size() - first;
}

}  // namespace lapknot::viewer
