#include "lapknot/engine/scene_environment.hpp"

#include <cmath>
#include <filesystem>

namespace lapknot::engine {

namespace {

using physics::Vec3;

Vec3 unit(const Reader& r) {
  const Vec3 v = r.vector3();
  if (v.norm() == 0) r.fail("must not be the zero vector");
  return v.normalized();
}

physics::InstrumentDefinition read_instrument(const Reader& r) {
  r.expect_object({"name", "pivot", "direction", "depth", "roll", "jaw_opening", "geometry"});
  physics::InstrumentDefinition d;
  if (r.has("name")) d.name = r.at("name").string();
  d.pose.pivot = r.at("pivot").vector3();
  d.pose.direction = unit(r.at("direction"));
  d.pose.depth = r.at("depth").number_in(0, 0.5);
  d.pose.roll = r.number_or("roll", 0, -1e3, 1e3);
  d.pose.jaw_opening = r.number_or("jaw_opening", 0, 0, 1);
  if (r.has("geometry")) {
    const Reader g = r.at("geometry");
    g.expect_object({"shaft_radius", "shaft_length", "jaw_length", "jaw_radius", "jaw_width", "max_half_angle",
                     "grasp_below", "release_above"});
    physics::InstrumentGeometry& geo = d.geometry;
    geo.shaft_radius = g.number_or("shaft_radius", geo.shaft_radius, 0, 0.02, true);
    geo.shaft_length = g.number_or("shaft_length", geo.shaft_length, 0, 1, true);
    geo.jaw_length = g.number_or("jaw_length", geo.jaw_length, 0, 0.05, true);
    geo.jaw_radius = g.number_or("jaw_radius", geo.jaw_radius, 0, 0.01, true);
    geo.jaw_width = g.number_or("jaw_width", geo.jaw_width, 0, 0.02, true);
    geo.max_half_angle = g.number_or("max_half_angle", geo.max_half_angle, 0, 1.5, true);
    geo.grasp_below = g.number_or("grasp_below", geo.grasp_below, 0, 1);
    geo.release_above = g.number_or("release_above", geo.release_above, geo.grasp_below, 1);
  }
  return d;
}

physics::PadDefinition read_pad(const Reader& r) {
  r.expect_object({"centre", "size", "mesh", "mesh_scale", "marks", "slit", "slit_opening", "slit_closing_force",
                   "avulsion_force", "deformable"});  // "deformable": scene_pad_fem.cpp
  physics::PadDefinition pad;
  if (r.has("mesh") == r.has("size")) r.fail("give exactly one of \"size\" (a box) or \"mesh\" (an OBJ or STL file)");
  if (r.has("size")) {
    pad.centre = r.at("centre").vector3();
    pad.size = r.at("size").vector3();
    if (!(pad.size.minCoeff() > 0)) r.at("size").fail("every extent must be > 0 (m)");
  } else {
    std::filesystem::path file = r.at("mesh").string();
    if (file.is_relative()) file = std::filesystem::path(r.source()).parent_path() / file;
    pad.mesh_file = file.string();
    pad.mesh_scale = r.number_or("mesh_scale", 1, 0, 1e3, true);
    if (r.has("centre")) r.at("centre").fail("a mesh pad is placed by its own coordinates; remove \"centre\"");
  }
  if (r.has("marks")) {
    const Reader marks = r.at("marks");
    for (std::size_t k = 0; k < marks.size(); ++k) pad.marks.push_back(marks.at(k).vector3());
  }
  if (r.has("slit")) {
    const Reader slit = r.at("slit");
    if (slit.size() != 2) slit.fail("must be [start, end]");
    pad.slit_start = slit.at(std::size_t{0}).vector3();
    pad.slit_end = slit.at(std::size_t{1}).vector3();
  }
  pad.slit_opening = r.number_or("slit_opening", pad.slit_opening, 0, 0.02);
  pad.slit_closing_force = r.number_or("slit_closing_force", pad.slit_closing_force, 0, 100, true);
  pad.avulsion_force = r.number_or("avulsion_force", pad.avulsion_force, 0, 1e3, true);
  return pad;
}

int instrument_index(const Reader& r, const std::vector<physics::InstrumentDefinition>& instruments) {
  if (r.value().is_string()) {
    const std::string name = r.string();
    for (std::size_t k = 0; k < instruments.size(); ++k) {
      if (instruments[k].name == name) return static_cast<int>(k);
    }
    r.fail("names no instrument of this scene");
  }
  return r.integer_in(-1, static_cast<int>(instruments.size()) - 1);
}

}  // namespace

std::optional<physics::EnvironmentDefinition> parse_environment(const Reader& root, const physics::ThreadModel& model,
                                                                const physics::ThreadState& initial) {
  if (!root.has("environment")) return std::nullopt;
  const Reader env = root.at("environment");
  env.expect_object({"instruments", "pad", "needle", "stitch", "friction", "friction_smoothing", "contact_stiffness",
                     "puncture_friction", "puncture_drag"});
  physics::EnvironmentDefinition def;
  def.friction = env.number_or("friction", def.friction, 0, 2);
  def.friction_smoothing = env.number_or("friction_smoothing", def.friction_smoothing, 0, 1, true);
  def.contact_stiffness = env.number_or("contact_stiffness", def.contact_stiffness, 0, 1e7, true);
  def.puncture_friction = env.number_or("puncture_friction", def.puncture_friction, 0, 2);
  def.puncture_drag = env.number_or("puncture_drag", def.puncture_drag, 0, 10);
  if (env.has("instruments")) {
    const Reader list = env.at("instruments");
    if (list.size() > 2) list.fail("at most 2 instruments");
    for (std::size_t k = 0; k < list.size(); ++k) def.instruments.push_back(read_instrument(list.at(k)));
  }
  if (env.has("pad")) def.pad = read_pad(env.at("pad"));
  if (env.has("needle")) {
    const Reader n = env.at("needle");
    n.expect_object({"type", "chord", "wire_diameter", "mass", "held_by", "position", "orientation"});
    physics::NeedleDefinition needle;
    needle.circle_fraction = n.has("type") ? (n.at("type").one_of({"3/8", "1/2"}) == "3/8" ? 0.375 : 0.5) : 0.375;
    needle.chord = n.number_or("chord", needle.chord, 0, 0.1, true);
    needle.wire_diameter = n.number_or("wire_diameter", needle.wire_diameter, 0, 0.005, true);
    needle.mass = n.number_or("mass", needle.mass, 0, 0.01, true);
    def.needle = needle;
    def.needle_start.held_by = n.has("held_by") ? instrument_index(n.at("held_by"), def.instruments) : -1;
    def.needle_start.position = n.at("position").vector3();
    if (n.has("orientation")) {
      const Reader q = n.at("orientation");
      if (q.size() != 4) q.fail("a unit quaternion [w, x, y, z]");
      Eigen::Quaterniond orientation(q.at(std::size_t{0}).number(), q.at(std::size_t{1}).number(),
                                     q.at(std::size_t{2}).number(), q.at(std::size_t{3}).number());
      if (std::abs(orientation.norm() - 1) > 1e-3) q.fail("a unit quaternion [w, x, y, z] (norm within 1e-3 of 1)");
      def.needle_start.orientation = orientation.normalized();
    }
    // The thread hangs from the swage: its first node must be there.
    const auto shape = physics::make_needle_shape(needle);
    const Vec3 swage = def.needle_start.position + def.needle_start.orientation * shape.swage();
    if (initial.node_count() > 0 && (initial.position[0] - swage).norm() > 0.5e-3) {
      n.at("position").fail("the thread's first point must be at the needle's swage, [" + std::to_string(swage.x()) + ", " +
                            std::to_string(swage.y()) + ", " + std::to_string(swage.z()) + "] (within 0.5 mm)");
    }
  }
  if (env.has("stitch")) {
    const Reader list = env.at("stitch");
    for (std::size_t k = 0; k < list.size(); ++k) {
      const Reader p = list.at(k);
      p.expect_object({"position", "normal", "kind"});
      physics::PunctureDefinition puncture;
      puncture.position = p.at("position").vector3();
      puncture.normal = p.has("normal") ? unit(p.at("normal")) : Vec3::UnitZ();
      puncture.entry = p.has("kind") ? p.at("kind").one_of({"entry", "exit"}) == "entry" : true;
      def.stitch.push_back(puncture);
    }
  }
  (void)model;
  return def;
}

}  // namespace lapknot::engine
