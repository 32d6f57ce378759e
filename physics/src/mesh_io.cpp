// OBJ and STL readers for pad meshes. Only what contact needs is read: the vertices and the
// faces (fanned into triangles); texture coordinates, normals, groups and materials are skipped.
#include "lapknot/physics/mesh_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "lapknot/common/error.hpp"

namespace lapknot::physics {

Vec3 TriangleMesh::lower() const {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  for (const Vec3& v : vertices) lo = lo.cwiseMin(v);
  return lo;
}

Vec3 TriangleMesh::upper() const {
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
  for (const Vec3& v : vertices) hi = hi.cwiseMax(v);
  return hi;
}

namespace {

std::string line_field(int line) { return "line " + std::to_string(line); }

TriangleMesh load_obj(const std::string& path, std::istream& in, double scale) {
  TriangleMesh mesh;
  std::string text;
  int line = 0;
  while (std::getline(in, text)) {
    ++line;
    std::istringstream words(text);
    std::string tag;
    if (!(words >> tag) || tag[0] == '#') continue;
    if (tag == "v") {
      double x, y, z;
      if (!(words >> x >> y >> z) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        throw InputError(path, line_field(line), "a vertex needs three finite numbers: \"v x y z\"");
      }
      mesh.vertices.push_back(scale * Vec3(x, y, z));
    } else if (tag == "f") {
      std::vector<int> corners;
      std::string corner;
      while (words >> corner) {
        int index = 0;
        try {
          std::size_t used = 0;
          index = std::stoi(corner, &used);
          if (used != corner.size() && corner[used] != '/') throw std::invalid_argument("junk");
        } catch (const std::exception&) {
          throw InputError(path, line_field(line), "face corner \"" + corner + "\" is not a vertex index");
        }
        const int count = static_cast<int>(mesh.vertices.size());
        const int resolved = index < 0 ? count + index : index - 1;
        if (index == 0 || resolved < 0 || resolved >= count) {
          throw InputError(path, line_field(line), "vertex index " + std::to_string(index) + " outside 1.." +
                                                       std::to_string(count) + " (or -1..-" + std::to_string(count) + ")");
        }
        corners.push_back(resolved);
      }
      if (corners.size() < 3) throw InputError(path, line_field(line), "a face needs at least 3 corners");
      for (std::size_t k = 1; k + 1 < corners.size(); ++k) mesh.triangles.push_back({corners[0], corners[k], corners[k + 1]});
    }
    // vt, vn, o, g, s, usemtl, mtllib: not needed for contact.
  }
  return mesh;
}

TriangleMesh load_stl(const std::string& path, const std::string& bytes, double scale) {
  TriangleMesh mesh;
  auto add = [&](const Vec3 (&v)[3]) {
    const int base = static_cast<int>(mesh.vertices.size());
    for (const Vec3& p : v) mesh.vertices.push_back(scale * p);
    mesh.triangles.push_back({base, base + 1, base + 2});
  };
  // Binary when the size matches the triangle count (some binary files begin with "solid" too).
  if (bytes.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    if (bytes.size() == 84 + 50ull * count) {
      for (std::uint32_t t = 0; t < count; ++t) {
        const char* record = bytes.data() + 84 + 50ull * t;
        Vec3 v[3];
        for (int k = 0; k < 3; ++k) {
          float xyz[3];
          std::memcpy(xyz, record + 12 + 12 * k, 12);
          v[k] = Vec3(xyz[0], xyz[1], xyz[2]);
          if (!v[k].allFinite()) throw InputError(path, "byte " + std::to_string(84 + 50ull * t), "non-finite vertex");
        }
        add(v);
      }
      return mesh;
    }
  }
  if (bytes.rfind("solid", 0) != 0) throw InputError(path, "byte 0", "neither ASCII STL (\"solid\") nor a binary STL of consistent size");
  std::istringstream in(bytes);
  std::string text;
  int line = 0, corner = 0;
  Vec3 v[3];
  while (std::getline(in, text)) {
    ++line;
    std::istringstream words(text);
    std::string tag;
    if (!(words >> tag)) continue;
    if (tag == "vertex") {
      double x, y, z;
      if (!(words >> x >> y >> z) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        throw InputError(path, line_field(line), "a vertex needs three finite numbers");
      }
      if (corner == 3) throw InputError(path, line_field(line), "a facet has more than 3 vertices");
      v[corner++] = Vec3(x, y, z);
    } else if (tag == "endloop") {
      if (corner != 3) throw InputError(path, line_field(line), "a facet needs exactly 3 vertices");
      add(v);
      corner = 0;
    }
  }
  return mesh;
}

}  // namespace

TriangleMesh load_mesh(const std::string& path, double scale) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "(file)", "cannot open the mesh file");
  std::string lower = path;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  TriangleMesh mesh;
  if (lower.ends_with(".obj")) {
    mesh = load_obj(path, in, scale);
  } else if (lower.ends_with(".stl")) {
    std::ostringstream bytes;
    bytes << in.rdbuf();
    mesh = load_stl(path, bytes.str(), scale);
  } else {
    throw InputError(path, "(file)", "mesh files must end in .obj or .stl");
  }
  if (mesh.triangles.empty()) throw InputError(path, "(file)", "the mesh has no triangles");
  return mesh;
}

}  // namespace lapknot::physics
