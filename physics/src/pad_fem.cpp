#include "lapknot/physics/pad_fem.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "lapknot/common/error.hpp"

namespace lapknot::physics {

namespace {

using Matrix12 = Eigen::Matrix<double, 12, 12>;

std::string number(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

struct Checker {
  const std::string& source;
  const std::string& prefix;
  void operator()(bool ok, const std::string& field, const std::string& range, double value) const {
    if (!ok) throw InputError(source, prefix + field, std::string("must be ") + range + ", got " + number(value));
  }
};

// The grid along one axis: cells of about `cell` over [lo, hi], at least `minimum` of them.
int cells_over(double extent, double cell, int minimum) {
  return std::max(minimum, static_cast<int>(std::lround(extent / cell)));
}

int cells_across_half(const PadFemDefinition& d) {
  return std::max(1, static_cast<int>(std::ceil(d.half_width / d.cell_size - 1e-9)));
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Linear stiffness of a linear tetrahedron: V B^T C B, isotropic, engineering shear strains.
Matrix12 element_stiffness(const Eigen::Matrix3d& rest_shape_inverse, double volume, const PadMaterial& m) {
  const double nu = m.poisson_ratio;
  const double lambda = m.young_modulus * nu / ((1 + nu) * (1 - 2 * nu));
  const double mu = m.young_modulus / (2 * (1 + nu));
  Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Zero();
  c.topLeftCorner<3, 3>().setConstant(lambda);
  c.topLeftCorner<3, 3>().diagonal().array() += 2 * mu;
  c.bottomRightCorner<3, 3>().diagonal().setConstant(mu);
  // Shape function gradients: rows of the inverse rest shape for nodes 1..3, node 0 their negative sum.
  std::array<Vec3, 4> grad;
  for (int a = 0; a < 3; ++a) grad[a + 1] = rest_shape_inverse.row(a).transpose();
  grad[0] = -(grad[1] + grad[2] + grad[3]);
  Eigen::Matrix<double, 6, 12> b = Eigen::Matrix<double, 6, 12>::Zero();
  for (int a = 0; a < 4; ++a) {
    const Vec3& g = grad[a];
    b(0, 3 * a) = g.x();
    b(1, 3 * a + 1) = g.y();
    b(2, 3 * a + 2) = g.z();
    b(3, 3 * a) = g.y(), b(3, 3 * a + 1) = g.x();      // xy
    b(4, 3 * a + 1) = g.z(), b(4, 3 * a + 2) = g.y();  // yz
    b(5, 3 * a) = g.z(), b(5, 3 * a + 2) = g.x();      // zx
  }
  return volume * b.transpose() * c * b;
}

Eigen::Matrix3d deformed_shape(const std::vector<Vec3>& x, const std::array<int, 4>& t) {
  Eigen::Matrix3d shape;
  shape << x[t[1]] - x[t[0]], x[t[2]] - x[t[0]], x[t[3]] - x[t[0]];
  return shape;
}

// Elastic displacement of an element's nodes in its rotated frame, u = R^T x - X (12).
Eigen::Matrix<double, 12, 1> corotated_displacement(const PadFemModel& model, const std::vector<Vec3>& x, int e,
                                                    const Eigen::Matrix3d& rotation) {
  Eigen::Matrix<double, 12, 1> u;
  for (int a = 0; a < 4; ++a) {
    const int node = model.tets[e][a];
    u.segment<3>(3 * a) = rotation.transpose() * x[node] - model.rest_position[node];
  }
  return u;
}

// Penetration of the slit's faces at a duplicated pair: positive when they overlap, else 0.
double face_overlap(const PadFemModel& model, const std::vector<Vec3>& x, const std::array<int, 2>& pair) {
  return std::max(0.0, -model.normal_W.dot(x[pair[1]] - x[pair[0]]));
}

struct Mesh {
  std::vector<Vec3> local;  // across, along, up
  std::vector<std::array<int, 4>> tets;
  std::vector<uint8_t> fixed;
  std::vector<std::array<int, 2>> pairs;
  std::vector<double> pair_along;
  std::vector<uint8_t> pair_on_top;
};

// The structured grid, its Kuhn split, and the cut (see the header).
Mesh generate_mesh(const PadFemDefinition& d) {
  const int half_cells = cells_across_half(d);
  const int nx = 2 * half_cells;
  const bool cut = d.slit_length > 0;
  // An even count along the slit, so that a pair of nodes sits at its centre (where the FLS marks are).
  const int slit_cells = cut ? 2 * cells_over(0.5 * d.slit_length, d.cell_size, 1) : 0;
  const int end_cells = d.end_margin > 0 ? cells_over(d.end_margin, d.cell_size, 1) : 0;
  const int ny = cut ? slit_cells + 2 * end_cells : std::max(1, end_cells * 2);
  const int nz = cells_over(d.thickness, d.cell_size, 2);
  const double hz = d.thickness / nz;
  const int depth_cells = std::clamp(static_cast<int>(std::lround(d.slit_depth / hz)), 1, nz - 1);

  std::vector<double> xs(nx + 1), ys(ny + 1), zs(nz + 1);
  for (int i = 0; i <= nx; ++i) xs[i] = d.half_width * (2.0 * i / nx - 1);
  const double half_length = 0.5 * d.slit_length;
  for (int j = 0; j <= ny; ++j) {
    if (!cut) {
      ys[j] = d.end_margin * (2.0 * j / ny - 1);
    } else if (j <= end_cells) {
      ys[j] = -half_length - d.end_margin * (1 - static_cast<double>(j) / end_cells);
    } else if (j <= end_cells + slit_cells) {
      ys[j] = -half_length + d.slit_length * (j - end_cells) / slit_cells;
    } else {
      ys[j] = half_length + d.end_margin * static_cast<double>(j - end_cells - slit_cells) / end_cells;
    }
  }
  for (int k = 0; k <= nz; ++k) zs[k] = -d.thickness + hz * k;

  Mesh mesh;
  auto grid_id = [&](int i, int j, int k) { return i + (nx + 1) * (j + (ny + 1) * k); };
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        mesh.local.emplace_back(xs[i], ys[j], zs[k]);
        mesh.fixed.push_back(k == 0 ? 1 : 0);
      }
  // The cut: nodes on the plane i = half_cells strictly inside the slit and above its bottom edge.
  std::vector<int> copy_of(mesh.local.size(), -1);
  const int tip_k = nz - depth_cells;
  if (cut) {
    for (int k = tip_k + 1; k <= nz; ++k)
      for (int j = end_cells + 1; j < end_cells + slit_cells; ++j) {
        const int original = grid_id(half_cells, j, k);
        copy_of[original] = static_cast<int>(mesh.local.size());
        const double along = ys[j] / half_length;
        const double depth_fraction = (zs[k] - zs[tip_k]) / (zs[nz] - zs[tip_k]);
        const double setback = 0.5 * d.slit_opening * std::sqrt(std::max(0.0, 1 - along * along)) * depth_fraction;
        Vec3 plus = mesh.local[original];
        plus.x() += setback;
        mesh.local[original].x() -= setback;
        mesh.local.push_back(plus);
        mesh.fixed.push_back(0);
        mesh.pairs.push_back({original, copy_of[original]});
        mesh.pair_along.push_back(ys[j]);
        mesh.pair_on_top.push_back(k == nz ? 1 : 0);
      }
  }
  // Kuhn's split: one tetrahedron per ordering of the axes, each a path from corner 000 to 111.
  static constexpr std::array<std::array<int, 3>, 6> kOrders = {
      {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const bool plus_side = i >= half_cells;
        for (const auto& order : kOrders) {
          std::array<int, 3> corner = {i, j, k};
          std::array<int, 4> tet;
          for (int step = 0; step <= 3; ++step) {
            if (step > 0) ++corner[order[step - 1]];
            int node = grid_id(corner[0], corner[1], corner[2]);
            if (plus_side && copy_of[node] >= 0) node = copy_of[node];
            tet[step] = node;
          }
          mesh.tets.push_back(tet);
        }
      }
  return mesh;
}

std::vector<std::array<int, 3>> boundary_triangles(const std::vector<Vec3>& x, const std::vector<std::array<int, 4>>& tets) {
  std::map<std::array<int, 3>, std::pair<int, std::array<int, 3>>> faces;  // sorted key -> count, outward face
  for (const auto& t : tets) {
    for (int opposite = 0; opposite < 4; ++opposite) {
      std::array<int, 3> face;
      int n = 0;
      for (int a = 0; a < 4; ++a)
        if (a != opposite) face[n++] = t[a];
      const Vec3 normal = (x[face[1]] - x[face[0]]).cross(x[face[2]] - x[face[0]]);
      if (normal.dot(x[t[opposite]] - x[face[0]]) > 0) std::swap(face[1], face[2]);
      std::array<int, 3> key = face;
      std::sort(key.begin(), key.end());
      auto& entry = faces[key];
      ++entry.first;
      entry.second = face;
    }
  }
  std::vector<std::array<int, 3>> surface;
  for (const auto& [key, entry] : faces)
    if (entry.first == 1) surface.push_back(entry.second);
  return surface;
}

// Index in the compressed values of (row, col); the pattern holds it by construction.
int value_slot(const Eigen::SparseMatrix<double>& m, int row, int col) {
  const int* rows = m.innerIndexPtr();
  const int* begin = rows + m.outerIndexPtr()[col];
  const int* end = rows + m.outerIndexPtr()[col + 1];
  const int* found = std::lower_bound(begin, end, row);
  LAPKNOT_ASSERT(found != end && *found == row, "pad system pattern misses an entry");
  return static_cast<int>(found - rows);
}

}  // namespace

double pad_fem_cell_across(const PadFemDefinition& d) { return d.half_width / cells_across_half(d); }

void validate(const PadFemDefinition& d, const std::string& source, const std::string& field_prefix) {
  const PadMaterial& m = d.material;
  const Checker require{source, field_prefix};
  require(std::isfinite(m.young_modulus) && m.young_modulus > 0, "material.young_modulus", "> 0 Pa", m.young_modulus);
  require(std::isfinite(m.poisson_ratio) && m.poisson_ratio > 0 && m.poisson_ratio < 0.5,
          "material.poisson_ratio", "in (0, 0.5)", m.poisson_ratio);
  require(std::isfinite(m.density) && m.density > 0, "material.density", "> 0 kg/m^3", m.density);
  require(std::isfinite(m.mass_damping) && m.mass_damping >= 0, "material.mass_damping", ">= 0 1/s", m.mass_damping);
  require(std::isfinite(m.stiffness_damping) && m.stiffness_damping >= 0, "material.stiffness_damping", ">= 0 s",
          m.stiffness_damping);
  require(std::isfinite(d.thickness) && d.thickness > 0 && d.thickness <= 1, "thickness", "in (0, 1] m", d.thickness);
  require(std::isfinite(d.half_width) && d.half_width > 0 && d.half_width <= 1, "half_width", "in (0, 1] m", d.half_width);
  require(std::isfinite(d.cell_size) && d.cell_size >= d.thickness / 64 && d.cell_size <= d.thickness, "cell_size",
          "between thickness / 64 and thickness", d.cell_size);
  require(std::isfinite(d.slit_length) && d.slit_length >= 0 && d.slit_length <= 1, "slit_length", "in [0, 1] m",
          d.slit_length);
  require(std::isfinite(d.end_margin) && d.end_margin >= 0 && d.end_margin <= 1, "end_margin", "in [0, 1] m",
          d.end_margin);
  require(d.slit_length > 0 || d.end_margin > 0, "end_margin", "> 0 m for an uncut block (slit_length 0)",
          d.end_margin);
  require(std::isfinite(d.slit_depth) && d.slit_depth > 0 && d.slit_depth < d.thickness, "slit_depth",
          "in (0, thickness) m", d.slit_depth);
  const double cell_across = pad_fem_cell_across(d);
  require(std::isfinite(d.slit_opening) && d.slit_opening >= 0 && d.slit_opening < cell_across, "slit_opening",
          std::string("in [0, ") + number(cell_across) + ") m (the width of a cell across the slit)", d.slit_opening);
  const Vec3 along(d.slit_direction.x(), d.slit_direction.y(), 0);
  require(along.allFinite() && along.norm() > 1e-9, "slit_direction", "a horizontal direction (x or y non-zero)",
          along.norm());
  require(d.slit_centre.allFinite() && d.slit_centre.cwiseAbs().maxCoeff() <= 10, "slit_centre",
          "within 10 m of the origin", d.slit_centre.cwiseAbs().maxCoeff());
  require(d.gravity.allFinite() && d.gravity.norm() <= 100, "gravity", "at most 100 m/s^2", d.gravity.norm());
  require(std::isfinite(d.face_contact_stiffness) && d.face_contact_stiffness >= 0, "face_contact_stiffness",
          ">= 0 N/m (0: the default)", d.face_contact_stiffness);
  require(std::isfinite(d.cg_tolerance) && d.cg_tolerance > 0 && d.cg_tolerance < 1, "cg_tolerance", "in (0, 1)",
          d.cg_tolerance);
  require(d.cg_max_iterations >= 1 && d.cg_max_iterations <= 100000, "cg_max_iterations", "in [1, 100000]",
          d.cg_max_iterations);
}

double PadFemModel::total_mass() const {
  double mass = 0;
  for (double m : node_mass) mass += m;
  return mass;
}

PadFemModel make_pad_fem_model(const PadFemDefinition& definition, const std::string& source,
                               const std::string& field_prefix) {
  validate(definition, source, field_prefix);
  PadFemModel model;
  model.definition = definition;
  model.along_W = Vec3(definition.slit_direction.x(), definition.slit_direction.y(), 0).normalized();
  model.normal_W = model.along_W.cross(Vec3::UnitZ());
  Mesh mesh = generate_mesh(definition);
  for (const Vec3& p : mesh.local)
    model.rest_position.push_back(definition.slit_centre + p.x() * model.normal_W + p.y() * model.along_W +
                                  p.z() * Vec3::UnitZ());
  model.fixed = std::move(mesh.fixed);
  model.slit_pairs = std::move(mesh.pairs);
  for (int p = 0; p < static_cast<int>(model.slit_pairs.size()); ++p)
    if (mesh.pair_on_top[p]) model.top_pairs.push_back(p);
  std::sort(model.top_pairs.begin(), model.top_pairs.end(),
            [&](int a, int b) { return mesh.pair_along[a] < mesh.pair_along[b]; });
  for (int p : model.top_pairs) model.top_pair_along.push_back(mesh.pair_along[p]);

  const int nodes = model.node_count();
  model.node_mass.assign(nodes, 0);
  for (auto tet : mesh.tets) {
    Eigen::Matrix3d shape = deformed_shape(model.rest_position, tet);
    if (shape.determinant() < 0) {
      std::swap(tet[2], tet[3]);
      shape = deformed_shape(model.rest_position, tet);
    }
    const double volume = shape.determinant() / 6;
    LAPKNOT_DEMAND(volume > 0, "pad mesh has a degenerate tetrahedron");
    model.tets.push_back(tet);
    model.volume.push_back(volume);
    model.rest_shape_inverse.push_back(shape.inverse());
    model.stiffness.push_back(element_stiffness(model.rest_shape_inverse.back(), volume, definition.material));
    for (int node : tet) model.node_mass[node] += definition.material.density * volume / 4;
  }
  model.surface = boundary_triangles(model.rest_position, model.tets);
  model.face_contact_stiffness = definition.face_contact_stiffness > 0
                                     ? definition.face_contact_stiffness
                                     : 100 * definition.material.young_modulus * definition.cell_size;
  model.dof_of_node.assign(nodes, -1);
  for (int n = 0; n < nodes; ++n)
    if (!model.fixed[n]) {
      model.dof_of_node[n] = model.dof_count;
      model.dof_count += 3;
    }
  return model;
}

// ---------------------------------------------------------------------------------------- state

PadFemState make_pad_fem_state(const PadFemModel& model) {
  PadFemState state;
  state.position = model.rest_position;
  state.velocity.assign(model.node_count(), Vec3::Zero());
  state.external_force.assign(model.node_count(), Vec3::Zero());
  return state;
}

int PadFemState::add_puncture(const PadFemModel& model, const Vec3& point_W) {
  PadPuncture best;
  double best_inside = -std::numeric_limits<double>::infinity();
  for (int e = 0; e < model.element_count(); ++e) {
    const auto& t = model.tets[e];
    const Vec3 local = deformed_shape(position, t).inverse() * (point_W - position[t[0]]);
    const Eigen::Vector4d weights(1 - local.sum(), local.x(), local.y(), local.z());
    if (weights.minCoeff() > best_inside) {
      best_inside = weights.minCoeff();
      best.element = e;
      best.weights = weights;
    }
  }
  LAPKNOT_DEMAND(best_inside >= -1e-4, "puncture point is outside the deformable pad");
  punctures.push_back(best);
  return static_cast<int>(punctures.size()) - 1;
}

Vec3 PadFemState::position_of(const PadFemModel& model, int puncture) const {
  LAPKNOT_DEMAND(puncture >= 0 && puncture < static_cast<int>(punctures.size()), "no such pad puncture");
  const PadPuncture& p = punctures[puncture];
  Vec3 point = Vec3::Zero();
  for (int a = 0; a < 4; ++a) point += p.weights[a] * position[model.tets[p.element][a]];
  return point;
}

void PadFemState::apply_force(const PadFemModel& model, int puncture, const Vec3& force) {
  LAPKNOT_DEMAND(puncture >= 0 && puncture < static_cast<int>(punctures.size()), "no such pad puncture");
  const PadPuncture& p = punctures[puncture];
  for (int a = 0; a < 4; ++a) external_force[model.tets[p.element][a]] += p.weights[a] * force;
}

// ----------------------------------------------------------------------------------- rotations

Eigen::Matrix3d polar_rotation(const Eigen::Matrix3d& f) {
  // Higham's iteration R <- (R + R^-T) / 2 converges quadratically to the polar factor for an F
  // that is not inverted; an inverted or nearly flat element takes the SVD, with the reflection
  // moved onto the smallest singular direction so that det R = +1.
  if (f.determinant() > 1e-6 * std::pow(f.norm(), 3)) {
    Eigen::Matrix3d r = f;
    for (int iteration = 0; iteration < 30; ++iteration) {
      const Eigen::Matrix3d next = 0.5 * (r + r.inverse().transpose());
      const double change = (next - r).cwiseAbs().maxCoeff();
      r = next;
      if (change < 1e-13) return r;
    }
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(f, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  if ((u * svd.matrixV().transpose()).determinant() < 0) u.col(2) *= -1;
  return u * svd.matrixV().transpose();
}

void pad_elastic_forces(const PadFemModel& model, const std::vector<Vec3>& position, PadRotation rotation,
                        std::vector<Vec3>& force) {
  force.assign(model.node_count(), Vec3::Zero());
  for (int e = 0; e < model.element_count(); ++e) {
    const Eigen::Matrix3d r = rotation == PadRotation::corotated
                                  ? polar_rotation(deformed_shape(position, model.tets[e]) * model.rest_shape_inverse[e])
                                  : Eigen::Matrix3d::Identity();
    const Eigen::Matrix<double, 12, 1> ku = model.stiffness[e] * corotated_displacement(model, position, e, r);
    for (int a = 0; a < 4; ++a) force[model.tets[e][a]] -= r * ku.segment<3>(3 * a);
  }
}

PadEnergy pad_energy(const PadFemModel& model, const PadFemState& state) {
  PadEnergy energy;
  for (int n = 0; n < model.node_count(); ++n) {
    energy.kinetic += 0.5 * model.node_mass[n] * state.velocity[n].squaredNorm();
    energy.gravity -= model.node_mass[n] * model.definition.gravity.dot(state.position[n] - model.rest_position[n]);
  }
  for (int e = 0; e < model.element_count(); ++e) {
    const Eigen::Matrix3d r = polar_rotation(deformed_shape(state.position, model.tets[e]) * model.rest_shape_inverse[e]);
    const Eigen::Matrix<double, 12, 1> u = corotated_displacement(model, state.position, e, r);
    energy.elastic += 0.5 * u.dot(model.stiffness[e] * u);
  }
  for (const auto& pair : model.slit_pairs) {
    const double overlap = face_overlap(model, state.position, pair);
    energy.face_contact += 0.5 * model.face_contact_stiffness * overlap * overlap;
  }
  return energy;
}

Vec3 pad_base_reaction(const PadFemModel& model, const PadFemState& state) {
  std::vector<Vec3> force;
  pad_elastic_forces(model, state.position, PadRotation::corotated, force);
  Vec3 reaction = Vec3::Zero();
  for (int n = 0; n < model.node_count(); ++n)
    if (model.fixed[n]) reaction -= force[n] + model.node_mass[n] * model.definition.gravity;
  return reaction;
}

double slit_gap_mm(const PadFemModel& model, const PadFemState& state, const Vec3& point_W) {
  const double half_length = 0.5 * model.definition.slit_length;
  const double along = model.along_W.dot(point_W - model.definition.slit_centre);
  if (model.top_pairs.empty() || std::abs(along) >= half_length) return 0;
  auto gap_of = [&](int k) {
    const auto& pair = model.slit_pairs[model.top_pairs[k]];
    return model.normal_W.dot(state.position[pair[1]] - state.position[pair[0]]);
  };
  // Knots: the slit's ends (gap 0, the rim is shared) and the top pairs between them.
  const auto& knots = model.top_pair_along;
  const int after = static_cast<int>(std::upper_bound(knots.begin(), knots.end(), along) - knots.begin());
  const double s0 = after == 0 ? -half_length : knots[after - 1];
  const double g0 = after == 0 ? 0 : gap_of(after - 1);
  const bool last = after == static_cast<int>(knots.size());
  const double s1 = last ? half_length : knots[after];
  const double g1 = last ? 0 : gap_of(after);
  const double t = (along - s0) / (s1 - s0);
  return 1000 * ((1 - t) * g0 + t * g1);
}

// ------------------------------------------------------------------------------------ workspace

PadFemWorkspace::PadFemWorkspace(const PadFemModel& model) {
  const int n = model.dof_count;
  // The pattern: a 3x3 block for every pair of free nodes sharing an element or a slit pair.
  std::vector<Eigen::Triplet<double>> entries;
  auto add_block = [&](int a, int b) {
    const int ra = model.dof_of_node[a], rb = model.dof_of_node[b];
    if (ra < 0 || rb < 0) return;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) entries.emplace_back(ra + i, rb + j, 0.0);
  };
  for (const auto& t : model.tets)
    for (int a : t)
      for (int b : t) add_block(a, b);
  for (const auto& pair : model.slit_pairs)
    for (int a : pair)
      for (int b : pair) add_block(a, b);
  system_.resize(n, n);
  system_.setFromTriplets(entries.begin(), entries.end());
  system_.makeCompressed();

  auto block_slots = [&](int a, int b, int* out) {
    const int ra = model.dof_of_node[a], rb = model.dof_of_node[b];
    for (int j = 0; j < 3; ++j) out[j] = ra < 0 || rb < 0 ? -1 : value_slot(system_, ra, rb + j);
  };
  element_slots_.resize(model.element_count());
  for (int e = 0; e < model.element_count(); ++e)
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) block_slots(model.tets[e][a], model.tets[e][b], &element_slots_[e][3 * (4 * a + b)]);
  pair_slots_.resize(model.slit_pairs.size());
  for (std::size_t p = 0; p < model.slit_pairs.size(); ++p) {
    const auto [a, b] = model.slit_pairs[p];
    block_slots(a, a, &pair_slots_[p][0]);
    block_slots(b, b, &pair_slots_[p][3]);
    block_slots(a, b, &pair_slots_[p][6]);
    block_slots(b, a, &pair_slots_[p][9]);
  }
  rotation_.assign(model.element_count(), Eigen::Matrix3d::Identity());
  rhs_.setZero(n);
  velocity_.setZero(n);
  diagonal_mass_.setZero(n);
  for (int node = 0; node < model.node_count(); ++node)
    if (model.dof_of_node[node] >= 0) diagonal_mass_.segment<3>(model.dof_of_node[node]).setConstant(model.node_mass[node]);
  elastic_force_.assign(model.node_count(), Vec3::Zero());
  cg_.setTolerance(model.definition.cg_tolerance);
  cg_.setMaxIterations(model.definition.cg_max_iterations);
}

// ----------------------------------------------------------------------------------------- step

namespace {

// Adds scale * block into the system's values at the three column slots of one 3x3 block.
void add_to_slots(double* values, const int* slots, const Eigen::Matrix3d& block, double scale) {
  if (slots[0] < 0) return;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) values[slots[j] + i] += scale * block(i, j);
}

}  // namespace

PadStepStatus step_pad(const PadFemModel& model, PadFemState& state, PadFemWorkspace& ws, double dt) {
  LAPKNOT_DEMAND(dt > 0 && std::isfinite(dt), "pad step needs dt > 0");
  auto start = std::chrono::steady_clock::now();
  ws.rotate_elements(model, state);
  ws.profile.rotations = seconds_since(start);

  // Assemble: forces, and M + h C + h^2 K with C = alpha M + beta K.
  start = std::chrono::steady_clock::now();
  ws.assemble_elements(model, state, dt);
  ws.assemble_slit_faces(model, state, dt);
  ws.assemble_inertia(model, state, dt);
  ws.profile.assemble = seconds_since(start);

  start = std::chrono::steady_clock::now();
  const bool solved = ws.solve_velocities(model);
  ws.profile.solve = seconds_since(start);

  start = std::chrono::steady_clock::now();
  const PadStepStatus status = ws.integrate(model, state, solved, dt);
  ws.profile.integrate = seconds_since(start);
  return status;
}

void PadFemWorkspace::rotate_elements(const PadFemModel& model, const PadFemState& state) {
  for (int e = 0; e < model.element_count(); ++e)
    rotation_[e] = polar_rotation(deformed_shape(state.position, model.tets[e]) * model.rest_shape_inverse[e]);
}

void PadFemWorkspace::assemble_elements(const PadFemModel& model, const PadFemState& state, double dt) {
  // The elastic forces, and (h^2 + h beta) R K R^T of every element into the cleared system.
  const PadMaterial& material = model.definition.material;
  double* values = system_.valuePtr();
  std::fill(values, values + system_.nonZeros(), 0.0);
  std::fill(elastic_force_.begin(), elastic_force_.end(), Vec3::Zero());
  const double stiffness_scale = dt * dt + dt * material.stiffness_damping;
  for (int e = 0; e < model.element_count(); ++e) {
    const Eigen::Matrix3d& r = rotation_[e];
    const Matrix12& k = model.stiffness[e];
    const Eigen::Matrix<double, 12, 1> ku = k * corotated_displacement(model, state.position, e, r);
    for (int a = 0; a < 4; ++a) {
      elastic_force_[model.tets[e][a]] -= r * ku.segment<3>(3 * a);
      for (int b = a; b < 4; ++b) {
        const Eigen::Matrix3d block = r * k.block<3, 3>(3 * a, 3 * b) * r.transpose();
        add_to_slots(values, &element_slots_[e][3 * (4 * a + b)], block, stiffness_scale);
        if (b != a) add_to_slots(values, &element_slots_[e][3 * (4 * b + a)], block.transpose(), stiffness_scale);
      }
    }
  }
}

void PadFemWorkspace::assemble_slit_faces(const PadFemModel& model, const PadFemState& state, double dt) {
  // The slit's faces: a penalty along the normal on each overlapping pair.
  double* values = system_.valuePtr();
  const Eigen::Matrix3d normal_block = model.face_contact_stiffness * model.normal_W * model.normal_W.transpose();
  for (std::size_t p = 0; p < model.slit_pairs.size(); ++p) {
    const auto& pair = model.slit_pairs[p];
    const double overlap = face_overlap(model, state.position, pair);
    if (overlap <= 0) continue;
    const Vec3 push = model.face_contact_stiffness * overlap * model.normal_W;  // on the plus face
    elastic_force_[pair[1]] += push;
    elastic_force_[pair[0]] -= push;
    const int* slots = pair_slots_[p].data();
    add_to_slots(values, slots + 0, normal_block, dt * dt);
    add_to_slots(values, slots + 3, normal_block, dt * dt);
    add_to_slots(values, slots + 6, normal_block, -dt * dt);
    add_to_slots(values, slots + 9, normal_block, -dt * dt);
  }
}

void PadFemWorkspace::assemble_inertia(const PadFemModel& model, const PadFemState& state, double dt) {
  // The right-hand side M v + h f, and (1 + h alpha) M on the diagonal.
  const PadMaterial& material = model.definition.material;
  for (int node = 0; node < model.node_count(); ++node) {
    const int row = model.dof_of_node[node];
    if (row < 0) continue;
    const double mass = model.node_mass[node];
    const Vec3 force = elastic_force_[node] + state.external_force[node] + mass * model.definition.gravity;
    rhs_.segment<3>(row) = mass * state.velocity[node] + dt * force;
  }
  for (int row = 0; row < model.dof_count; ++row)
    system_.coeffRef(row, row) += (1 + dt * material.mass_damping) * diagonal_mass_[row];
}

bool PadFemWorkspace::solve_velocities(const PadFemModel& model) {
  if (model.definition.solver == PadSolver::ldlt) {
    if (!pattern_analysed_) {
      ldlt_.analyzePattern(system_);
      pattern_analysed_ = true;
    }
    ldlt_.factorize(system_);
    if (ldlt_.info() != Eigen::Success) return false;
    velocity_ = ldlt_.solve(rhs_);
    return true;
  }
  cg_.compute(system_);
  velocity_ = cg_.solveWithGuess(rhs_, velocity_);  // warm start: the last velocities
  last_cg_iterations = static_cast<int>(cg_.iterations());
  return cg_.info() == Eigen::Success;
}

PadStepStatus PadFemWorkspace::integrate(const PadFemModel& model, PadFemState& state, bool solved, double dt) {
  // The new velocities and positions, or the positions kept and the pad stopped.
  PadStepStatus status = PadStepStatus::ok;
  if (!solved) status = PadStepStatus::solver_failed;
  else if (!velocity_.allFinite()) status = PadStepStatus::non_finite;
  if (status == PadStepStatus::ok) {
    for (int node = 0; node < model.node_count(); ++node) {
      const int row = model.dof_of_node[node];
      if (row < 0) continue;
      state.velocity[node] = velocity_.segment<3>(row);
      state.position[node] += dt * state.velocity[node];
    }
  } else {
    std::fill(state.velocity.begin(), state.velocity.end(), Vec3::Zero());
    velocity_.setZero();
    ++state.failed_steps;
  }
  std::fill(state.external_force.begin(), state.external_force.end(), Vec3::Zero());
  state.time += dt;
  ++state.steps;
  state.last_status = status;
  return status;
}

}  // namespace lapknot::physics
