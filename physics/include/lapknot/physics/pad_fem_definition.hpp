#pragma once
// What a deformable pad is made of and how it is meshed (pad_fem.hpp builds the model from it). A
// header of its own, light (Eigen/Core only), so a scene can hold a definition without the sparse
// solvers' headers.
#include <string>

#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

// Silicone of a suture training pad: Ecoflex 00-30 (docs/pad.md for the source of each value).
struct PadMaterial {
  double young_modulus = 70e3;   // Pa, > 0: small-strain modulus of Ecoflex 00-30
  double poisson_ratio = 0.45;   // in (0, 0.5): nearly incompressible, kept below 0.5 (linear tets lock)
  double density = 1070;         // kg/m^3, > 0
  double mass_damping = 2;       // 1/s, >= 0: Rayleigh alpha (C = alpha M + beta K)
  double stiffness_damping = 2e-3;  // s, >= 0: Rayleigh beta
};

enum class PadSolver { ldlt, conjugate_gradient };

struct PadFemDefinition {
  PadMaterial material;
  // Frame: the slit runs along slit_direction (horizontal) through slit_centre on the top face; the
  // block spans +-half_width across it, the slit length plus end_margin at each end along it, and
  // thickness below the top face. The bottom face is fixed.
  Vec3 slit_centre = Vec3::Zero();         // m, top face, middle of the slit
  Vec3 slit_direction = Vec3::UnitY();     // horizontal (z component ignored), normalised here
  double slit_length = 0.02;               // m, >= 0 (0: an uncut block)
  double slit_depth = 0.006;               // m, > 0, < thickness: the cut, from the top face down
  double slit_opening = 2e-3;              // m, >= 0, < cell width: rest gap of the faces at the top centre
  double half_width = 0.012;               // m, > 0: across the slit, each side
  double end_margin = 0.004;               // m, >= 0: along the slit beyond each end
  double thickness = 0.01;                 // m, > 0
  double cell_size = 0.0042;               // m, > 0: target edge of the grid cells (snapped per axis);
                                           // 4.2 mm: 504 elements, a step well under 1 ms (docs/pad.md)
  Vec3 gravity = Vec3(0, 0, -9.81);        // m/s^2
  double face_contact_stiffness = 0;       // N/m per duplicated pair; 0: 100 E times the cell size
  PadSolver solver = PadSolver::ldlt;
  double cg_tolerance = 1e-6;              // relative residual, conjugate gradient only
  int cg_max_iterations = 200;
};

// Refuses a definition a model cannot be built from: an InputError naming source and the field
// (field_prefix + e.g. "material.young_modulus") with its allowed range.
void validate(const PadFemDefinition& definition, const std::string& source, const std::string& field_prefix = "");

// Width (m) of the grid cells across the slit, which bounds slit_opening.
double pad_fem_cell_across(const PadFemDefinition& definition);

}  // namespace lapknot::physics
