#include "lapknot/engine/scene_pad_fem.hpp"

#include <sstream>

namespace lapknot::engine {

namespace {

using physics::Vec3;

// A value when the key is there (Reader checks that it is a finite number); the ranges are the
// model's own (physics::validate), which names the same JSON path.
void read_number(const Reader& r, const std::string& key, double& value) {
  if (r.has(key)) value = r.at(key).number();
}

}  // namespace

std::optional<physics::PadFemDefinition> parse_deformable_pad(const Reader& root,
                                                              const std::optional<physics::EnvironmentDefinition>& environment) {
  if (!root.has("environment") || !root.at("environment").has("pad")) return std::nullopt;
  const Reader pad_json = root.at("environment").at("pad");
  if (!pad_json.has("deformable")) return std::nullopt;
  const Reader r = pad_json.at("deformable");
  r.expect_object({"material", "half_width", "end_margin", "slit_depth", "cell_size", "solver", "face_contact_stiffness"});
  physics::PadFemDefinition d;
  if (r.has("material")) {
    const Reader m = r.at("material");
    m.expect_object({"young_modulus", "poisson_ratio", "density", "mass_damping", "stiffness_damping"});
    read_number(m, "young_modulus", d.material.young_modulus);
    read_number(m, "poisson_ratio", d.material.poisson_ratio);
    read_number(m, "density", d.material.density);
    read_number(m, "mass_damping", d.material.mass_damping);
    read_number(m, "stiffness_damping", d.material.stiffness_damping);
  }
  read_number(r, "half_width", d.half_width);
  read_number(r, "end_margin", d.end_margin);
  read_number(r, "slit_depth", d.slit_depth);
  read_number(r, "cell_size", d.cell_size);
  read_number(r, "face_contact_stiffness", d.face_contact_stiffness);
  if (r.has("solver"))
    d.solver = r.at("solver").one_of({"ldlt", "conjugate_gradient"}) == "ldlt" ? physics::PadSolver::ldlt
                                                                                : physics::PadSolver::conjugate_gradient;

  // Placed on the rigid pad's slit, through the pad's whole thickness.
  const physics::PadDefinition& pad = *environment->pad;
  if (!pad.mesh_file.empty()) r.fail("a deformable pad needs a box pad (\"size\"), not a mesh");
  const Vec3 slit = pad.slit_end - pad.slit_start;
  const Vec3 slit_flat(slit.x(), slit.y(), 0);
  if (slit_flat.norm() < 1e-6) r.fail("a deformable pad needs the pad's \"slit\" (start and end 1 um apart or more, horizontally)");
  const double top = pad.centre.z() + 0.5 * pad.size.z();
  d.slit_centre = 0.5 * (pad.slit_start + pad.slit_end);
  d.slit_centre.z() = top;
  d.slit_direction = slit_flat;
  d.slit_length = slit_flat.norm();
  d.slit_opening = pad.slit_opening;
  d.thickness = pad.size.z();
  if (!(d.slit_opening < physics::pad_fem_cell_across(d))) {
    std::ostringstream message;
    message << "slit_opening must be below the deformable block's cell width across the slit, "
            << physics::pad_fem_cell_across(d) << " m (a finer cell_size, or a smaller opening)";
    pad_json.fail(message.str());
  }
  physics::validate(d, r.source(), r.path() + ".");
  // The block's footprint on the pad's top face.
  const Vec3 along = slit_flat.normalized(), across = along.cross(Vec3::UnitZ());
  for (double u : {-1.0, 1.0})
    for (double v : {-1.0, 1.0}) {
      const Vec3 corner = d.slit_centre + u * d.half_width * across + v * (0.5 * d.slit_length + d.end_margin) * along;
      const Vec3 offset = (corner - pad.centre).cwiseAbs();
      if (offset.x() > 0.5 * pad.size.x() + 1e-9 || offset.y() > 0.5 * pad.size.y() + 1e-9) {
        r.fail("the block around the slit (half_width across it, end_margin beyond its ends) must lie within the pad's top face");
      }
    }
  return d;
}

}  // namespace lapknot::engine
