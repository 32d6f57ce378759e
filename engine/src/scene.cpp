#include "lapknot/engine/scene.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "lapknot/engine/json_reader.hpp"
#include "lapknot/engine/scene_environment.hpp"
#include "lapknot/engine/scene_pad_fem.hpp"

namespace lapknot::engine {

namespace {

physics::ThreadMaterial preset(const Reader& r) {
  return physics::suture_preset(r.one_of(physics::suture_preset_names()));
}

physics::ThreadModel read_thread(const Reader& thread) {
  thread.expect_object({"material", "springs"});
  if (thread.has("material") == thread.has("springs")) thread.fail("give exactly one of \"material\" or \"springs\"");
  try {
    if (thread.has("material")) {
      const Reader m = thread.at("material");
      m.expect_object({"preset", "length", "nodes", "diameter", "density", "youngs_modulus", "poisson_ratio", "bending_fraction",
                       "environment_damping_rate", "internal_damping_rate", "torsion_environment_damping_rate",
                       "torsion_internal_damping_rate", "contact_strength", "self_friction", "breaking_load", "stiffness_scale",
                       "mass_scale"});
      physics::ThreadMaterial t = m.has("preset") ? preset(m.at("preset")) : physics::ThreadMaterial{};
      constexpr double inf = std::numeric_limits<double>::infinity();
      t.length = m.number_or("length", t.length, 0, 10, true);
      if (m.has("nodes")) t.node_count = m.at("nodes").integer_in(2, kMaxSceneNodes);
      t.diameter = m.number_or("diameter", t.diameter, 0, 0.01, true);
      t.density = m.number_or("density", t.density, 0, 1e5, true);
      t.youngs_modulus = m.number_or("youngs_modulus", t.youngs_modulus, 0, 1e12, true);
      t.poisson_ratio = m.number_or("poisson_ratio", t.poisson_ratio, -1, 0.5, true);
      t.bending_fraction = m.number_or("bending_fraction", t.bending_fraction, 0, 1, true);
      t.environment_damping_rate = m.number_or("environment_damping_rate", t.environment_damping_rate, 0, 1e6);
      t.internal_damping_rate = m.number_or("internal_damping_rate", t.internal_damping_rate, 0, 1e6);
      t.torsion_environment_damping_rate =
          m.number_or("torsion_environment_damping_rate", t.torsion_environment_damping_rate, 0, 1e6);
      t.torsion_internal_damping_rate = m.number_or("torsion_internal_damping_rate", t.torsion_internal_damping_rate, 0, 1e6);
      t.contact_strength = m.number_or("contact_strength", t.contact_strength, 0, 1e3);
      t.self_friction = m.number_or("self_friction", t.self_friction, 0, 2);
      t.breaking_load = m.number_or("breaking_load", t.breaking_load, 0, inf, true);
      t.stiffness_scale = m.number_or("stiffness_scale", t.stiffness_scale, 0, 1e3, true);
      t.mass_scale = m.number_or("mass_scale", t.mass_scale, 0, 1e6, true);
      return physics::make_model(t);
    }
    const Reader s = thread.at("springs");
    s.expect_object({"node_count", "link_rest_length", "node_mass", "node_inertia", "stretch_stiffness", "bend_stiffness",
                     "torsion_stiffness", "twist_coupling_stiffness", "environment_damping", "internal_damping",
                     "torsion_environment_damping", "torsion_internal_damping", "diameter", "contact_strength",
                     "contact_decay", "self_friction", "breaking_load"});
    physics::SpringConstants c;
    constexpr double inf = std::numeric_limits<double>::infinity();
    c.node_count = s.at("node_count").integer_in(2, kMaxSceneNodes);
    c.link_rest_length = s.at("link_rest_length").number_in(0, 1, true);
    c.node_mass = s.at("node_mass").number_in(0, inf, true);
    c.node_inertia = s.number_or("node_inertia", c.node_inertia, 0, inf, true);
    c.stretch_stiffness = s.at("stretch_stiffness").number_in(0, inf);
    c.bend_stiffness = s.number_or("bend_stiffness", c.bend_stiffness, 0, inf);
    c.torsion_stiffness = s.number_or("torsion_stiffness", c.torsion_stiffness, 0, inf);
    c.twist_coupling_stiffness = s.number_or("twist_coupling_stiffness", c.twist_coupling_stiffness, 0, inf);
    c.environment_damping = s.number_or("environment_damping", c.environment_damping, 0, inf);
    c.internal_damping = s.number_or("internal_damping", c.internal_damping, 0, inf);
    c.torsion_environment_damping = s.number_or("torsion_environment_damping", c.torsion_environment_damping, 0, inf);
    c.torsion_internal_damping = s.number_or("torsion_internal_damping", c.torsion_internal_damping, 0, inf);
    c.diameter = s.number_or("diameter", c.diameter, 0, 0.01, true);
    c.contact_strength = s.number_or("contact_strength", c.contact_strength, 0, 1e3);
    c.contact_decay = s.number_or("contact_decay", c.contact_decay, 0, inf);
    c.self_friction = s.number_or("self_friction", c.self_friction, 0, 2);
    c.breaking_load = s.number_or("breaking_load", c.breaking_load, 0, inf, true);
    return physics::make_model(c);
  } catch (const std::invalid_argument& e) {
    thread.fail(e.what());
  }
}

int resolve_node(const Reader& r, int node_count) {
  const int index = r.integer_in(-node_count, node_count - 1);
  return index < 0 ? node_count + index : index;
}

// The steps and frames a run of the scene takes (run_scene's counts), against the limits.
void check_run_size(const Reader& root, const Scene& scene) {
  const double steps = std::round(scene.duration / scene.dt);
  if (steps > static_cast<double>(kMaxSceneSteps)) {
    std::ostringstream message;
    message << "is " << scene.duration << " s at dt = " << scene.dt << " s, " << steps << " steps; allowed at most "
            << kMaxSceneSteps << " steps (duration / integrator.dt): shorten the duration or lengthen dt";
    root.at("duration").fail(message.str());
  }
  const long frame_every = std::max(1L, std::lround(scene.output_interval / scene.dt));
  const long frames = 1 + (static_cast<long>(steps) + frame_every - 1) / frame_every;
  const long points = frames * scene.model.node_count;
  if (frames > kMaxSceneFrames || points > kMaxSceneFramePoints) {
    std::ostringstream message;
    message << "gives " << frames << " frames of " << scene.model.node_count << " nodes; allowed at most " << kMaxSceneFrames
            << " frames and " << kMaxSceneFramePoints << " frames x nodes: lengthen output_interval";
    const Reader field = root.has("output_interval") ? root.at("output_interval") : root.at("duration");
    field.fail(message.str());
  }
}

// The initial state from "shape": a straight line or given points, the torsion rising evenly
// from 0 at the first node to "twist" at the last. Returns the twist (0 without one).
double read_shape(const Reader& shape, Scene& scene) {
  const physics::ThreadModel& model = scene.model;
  const int n = model.node_count;
  shape.expect_object({"straight", "points", "twist"});
  if (shape.has("straight") == shape.has("points")) shape.fail("give exactly one of \"straight\" or \"points\"");
  try {
    if (shape.has("straight")) {
      const Reader s = shape.at("straight");
      s.expect_object({"start", "direction"});
      const Vec3 direction = s.at("direction").vector3();
      if (direction.norm() == 0) s.at("direction").fail("must not be the zero vector");
      scene.initial = physics::make_straight_state(model, s.at("start").vector3(), direction);
    } else {
      const Reader p = shape.at("points");
      std::vector<Vec3> points;
      for (std::size_t k = 0; k < p.size(); ++k) points.push_back(p.at(k).vector3());
      scene.initial = physics::make_state_along(model, points);
    }
  } catch (const std::invalid_argument& e) {
    shape.fail(e.what());
  }
  const double initial_twist = shape.has("twist") ? shape.at("twist").number_in(-1e4, 1e4) : 0.0;
  for (int i = 0; i < n; ++i) scene.initial.torsion[i] = initial_twist * i / std::max(1, n - 1);
  return initial_twist;
}

// What the scene does beyond hanging still, which decides the default switches: twist (an
// initial twist or a torsion keyframe) and motion (a keyframe or a force).
struct SceneActivity {
  bool any_torsion = false, any_moving = false;
};

// A keyframed control's keyframes, strictly increasing in time, each at a position or at an
// offset from the node's start.
void read_keyframes(const Reader& frames, const Vec3& start, SceneControl& control, SceneActivity& activity) {
  if (frames.size() == 0) frames.fail("needs at least one keyframe");
  for (std::size_t j = 0; j < frames.size(); ++j) {
    const Reader f = frames.at(j);
    f.expect_object({"t", "position", "offset", "torsion"});
    Keyframe key;
    key.t = f.at("t").number_in(0, 1e6);
    if (j > 0 && key.t <= control.keyframes.back().t) f.at("t").fail("keyframe times must increase strictly");
    if (f.has("position") == f.has("offset")) f.fail("give exactly one of \"position\" or \"offset\" (from the node's start)");
    key.position = f.has("position") ? f.at("position").vector3() : Vec3(start + f.at("offset").vector3());
    if (f.has("torsion")) {
      key.torsion = f.at("torsion").number_in(-1e4, 1e4);
      activity.any_torsion = true;
    }
    control.keyframes.push_back(key);
  }
}

// The "controls": each node controlled at most once, pinned, keyframed or pushed by a force.
void read_controls(const Reader& root, Scene& scene, SceneActivity& activity) {
  if (!root.has("controls")) return;
  const int n = scene.model.node_count;
  const Reader controls = root.at("controls");
  std::vector<char> used(static_cast<std::size_t>(n), 0);
  for (std::size_t k = 0; k < controls.size(); ++k) {
    const Reader c = controls.at(k);
    c.expect_object({"node", "kind", "keyframes", "force"});
    SceneControl control;
    control.node = resolve_node(c.at("node"), n);
    if (used[control.node]) c.at("node").fail("node " + std::to_string(control.node) + " is controlled twice");
    used[control.node] = 1;
    const std::string kind = c.at("kind").one_of({"pinned", "keyframes", "force"});
    if (kind == "pinned") {
      control.kind = SceneControl::Kind::Pinned;
    } else if (kind == "force") {
      control.kind = SceneControl::Kind::Force;
      control.force = c.at("force").vector3();
      activity.any_moving = true;
    } else {
      control.kind = SceneControl::Kind::Keyframes;
      read_keyframes(c.at("keyframes"), scene.initial.position[control.node], control, activity);
      activity.any_moving = true;
    }
    scene.controls.push_back(control);
  }
}

// The "integrator": its method, dt, Newton iterations and sub-steps. Returns the sub-steps
// choice ("auto" or "none").
std::string read_integrator(const Reader& integrator, Scene& scene) {
  integrator.expect_object({"method", "dt", "newton_iterations", "substeps"});
  const std::string method = integrator.at("method").one_of({"implicit-euler", "semi-implicit-euler"});
  scene.options.integrator =
      method == "implicit-euler" ? physics::Integrator::ImplicitEuler : physics::Integrator::SemiImplicitEuler;
  scene.dt = integrator.at("dt").number_in(0, 0.1, true);
  if (integrator.has("newton_iterations")) scene.options.newton_iterations = integrator.at("newton_iterations").integer_in(1, 50);
  const std::string substeps = integrator.has("substeps") ? integrator.at("substeps").one_of({"auto", "none"}) : "auto";
  scene.options.adaptive_substeps = substeps == "auto";
  return substeps;
}

// The force terms: defaults derived from what the scene contains, then the file's own "switches".
void read_switches(const Reader& root, bool shaped_by_points, const SceneActivity& activity, physics::ThreadModel& model) {
  physics::TermSwitches& terms = model.terms;
  terms.gravity = model.gravity.norm() > 0;
  terms.twist = terms.twist_coupling = activity.any_torsion;
  terms.self_contact = terms.contact_projection = shaped_by_points || activity.any_moving;
  if (!root.has("switches")) return;
  const Reader sw = root.at("switches");
  sw.expect_object({"stretch", "bend", "twist", "twist_coupling", "gravity", "damping", "self_contact", "contact_projection"});
  terms.stretch = sw.boolean_or("stretch", terms.stretch);
  terms.bend = sw.boolean_or("bend", terms.bend);
  terms.twist = sw.boolean_or("twist", terms.twist);
  terms.twist_coupling = sw.boolean_or("twist_coupling", terms.twist && terms.twist_coupling) && terms.twist;
  terms.gravity = sw.boolean_or("gravity", terms.gravity);
  terms.damping = sw.boolean_or("damping", terms.damping);
  terms.self_contact = sw.boolean_or("self_contact", terms.self_contact);
  terms.contact_projection = sw.boolean_or("contact_projection", terms.self_contact) && terms.self_contact;
}

// The explicit scheme: sub-steps to its stability limit ("auto"), or a dt within it.
void check_explicit_stability(const Reader& integrator, const std::string& substeps, Scene& scene) {
  if (scene.options.integrator != physics::Integrator::SemiImplicitEuler) return;
  const auto limit = physics::explicit_stability_limit(scene.model);
  if (substeps == "auto") {
    scene.options.explicit_auto_substeps = true;
  } else if (scene.dt > limit.dt_max) {
    std::ostringstream message;
    message << "dt = " << scene.dt << " s exceeds the explicit scheme's stability limit " << limit.dt_max
            << " s (set by " << limit.limited_by << "); use dt <= " << limit.dt_max
            << ", \"substeps\": \"auto\", the implicit-euler method, or a softened material";
    integrator.at("dt").fail(message.str());
  }
}

}  // namespace

Scene load_scene(const std::string& path) { return parse_scene(Reader::parse_file(path), path); }

Scene parse_scene(const nlohmann::json& document, const std::string& source) {
  const Reader root(document, source);
  root.expect_object({"version", "name", "description", "thread", "shape", "gravity", "integrator", "duration",
                      "output_interval", "controls", "switches", "environment"});
  if (root.has("version")) root.at("version").integer_in(1, 1);
  Scene scene;
  scene.source = source;
  scene.name = root.has("name") ? root.at("name").string() : source;
  if (root.has("description")) root.at("description").string();  // text for people; must be text
  scene.model = read_thread(root.at("thread"));
  scene.model.gravity = root.has("gravity") ? root.at("gravity").vector3() : Vec3(0, 0, -9.81);
  const Reader shape = root.at("shape");
  SceneActivity activity;
  activity.any_torsion = read_shape(shape, scene) != 0;
  read_controls(root, scene, activity);
  const Reader integrator = root.at("integrator");
  const std::string substeps = read_integrator(integrator, scene);
  scene.duration = root.at("duration").number_in(0, 1e5, true);
  scene.output_interval = root.has("output_interval") ? root.at("output_interval").number_in(0, 1e5, true) : scene.duration / 100;
  check_run_size(root, scene);
  read_switches(root, shape.has("points"), activity, scene.model);
  check_explicit_stability(integrator, substeps, scene);
  scene.stiffness_treatment = scene.model.softening.empty() ? "real" : scene.model.softening;
  scene.environment = parse_environment(root, scene.model, scene.initial);
  scene.deformable_pad = parse_deformable_pad(root, scene.environment);
  return scene;
}

namespace {
Vec3 catmull_rom(const std::vector<Keyframe>& k, std::size_t i, double u) {
  // Segment i..i+1 at parameter u in [0, 1], tangents from the neighbours (non-uniform times).
  const Keyframe& a = k[i];
  const Keyframe& b = k[i + 1];
  const double span = b.t - a.t;
  auto slope = [&](std::size_t j) -> Vec3 {
    if (j == 0 || j + 1 >= k.size()) return Vec3::Zero();  // start and end at rest
    return (k[j + 1].position - k[j - 1].position) / (k[j + 1].t - k[j - 1].t);
  };
  const Vec3 ma = slope(i) * span, mb = slope(i + 1) * span;
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * a.position + (u3 - 2 * u2 + u) * ma + (-2 * u3 + 3 * u2) * b.position + (u3 - u2) * mb;
}
}  // namespace

void controls_at(const Scene& scene, const physics::ThreadState& start, double t, std::vector<physics::ControlNode>& out) {
  out.clear();
  for (const SceneControl& c : scene.controls) {
    physics::ControlNode node;
    node.node = c.node;
    switch (c.kind) {
      case SceneControl::Kind::Pinned:
        node.position = start.position[c.node];
        break;
      case SceneControl::Kind::Force:
        node.kind = physics::ControlNode::Kind::Force;
        node.force = c.force;
        break;
      case SceneControl::Kind::Keyframes: {
        const auto& k = c.keyframes;
        if (t <= k.front().t) {
          // Before the first keyframe: blend from the initial pose (smoothstep) to it.
          const double u = k.front().t > 0 ? std::clamp(t / k.front().t, 0.0, 1.0) : 1.0;
          const double w = u * u * (3 - 2 * u);
          node.position = (1 - w) * start.position[c.node] + w * k.front().position;
          if (k.front().torsion) {
            node.drives_torsion = true;
            node.torsion = (1 - w) * start.torsion[c.node] + w * *k.front().torsion;
          }
        } else if (t >= k.back().t) {
          node.position = k.back().position;
          if (k.back().torsion) node.drives_torsion = true, node.torsion = *k.back().torsion;
        } else {
          std::size_t i = 0;
          while (k[i + 1].t < t) ++i;
          const double u = (t - k[i].t) / (k[i + 1].t - k[i].t);
          node.position = catmull_rom(k, i, u);
          if (k[i].torsion && k[i + 1].torsion) {
            node.drives_torsion = true;
            node.torsion = *k[i].torsion + u * (*k[i + 1].torsion - *k[i].torsion);
          }
        }
        break;
      }
    }
    out.push_back(node);
  }
}

namespace {
void check_plausible(const Scene& scene, RunStats& stats);
}  // namespace

RunResult run_scene(const Scene& scene, const std::function<void(const Frame&)>& on_frame) {
  RunResult result;
  physics::Simulator sim(scene.model, scene.options);
  physics::ThreadState state = scene.initial;
  std::vector<physics::ControlNode> controls;
  controls.reserve(scene.controls.size());
  const long steps = std::lround(scene.duration / scene.dt);
  const long frame_every = std::max(1L, std::lround(scene.output_interval / scene.dt));
  RunStats& stats = result.stats;
  stats.energy_start = physics::compute_energy(scene.model, state).total();
  stats.energy_max = stats.energy_start;
  // With every control pinned (no keyframes, no applied force) nothing does work on the thread.
  const bool passive = std::all_of(scene.controls.begin(), scene.controls.end(),
                                   [](const SceneControl& c) { return c.kind == SceneControl::Kind::Pinned; });
  stats.min_gap = std::numeric_limits<double>::infinity();
  auto emit = [&]() {
    Frame f;
    f.t = state.time;
    f.points = state.position;
    if (scene.model.terms.twist) f.twist = state.torsion;
    const auto forces = sim.control_forces();  // empty before the first step
    for (std::size_t k = 0; k < controls.size(); ++k) {
      if (controls[k].kind != physics::ControlNode::Kind::Pose) continue;
      f.forces.emplace_back(controls[k].node, k < forces.size() ? forces[k] : Vec3::Zero());
    }
    for (const auto& c : sim.contacts()) f.contacts.push_back({c.link_a, c.link_b});
    if (on_frame) on_frame(f);
    result.frames.push_back(std::move(f));
  };
  const auto wall_start = std::chrono::steady_clock::now();
  controls_at(scene, scene.initial, 0, controls);
  emit();
  for (long k = 1; k <= steps; ++k) {
    controls_at(scene, scene.initial, k * scene.dt, controls);
    const auto report = sim.step(state, controls, scene.dt);
    if (report.status != physics::StepStatus::Ok) {
      std::ostringstream w;
      w << "t = " << state.time << " s: " << physics::to_string(report.status) << " at stage " << report.stage;
      if (report.node >= 0) w << ", node " << report.node;
      w << "; run stopped, last good state kept";
      stats.warnings.push_back(w.str());
      stats.completed = false;
      break;
    }
    ++stats.steps;
    stats.max_strain = std::max(stats.max_strain, sim.max_strain());
    if (passive) stats.energy_max = std::max(stats.energy_max, physics::compute_energy(scene.model, state).total() + sim.contact_energy());
    for (int link = 0; link < scene.model.link_count(); ++link) {
      const double tension = physics::link_tension(scene.model, state, link);
      if (tension > stats.max_tension) stats.max_tension = tension, stats.max_tension_link = link;
    }
    if (scene.model.terms.self_contact) stats.min_gap = std::min(stats.min_gap, sim.min_link_distance());
    if (k % frame_every == 0 || k == steps) emit();
  }
  stats.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  stats.stage_seconds = sim.profile().seconds;
  stats.substeps = sim.profile().substeps;
  stats.energy_end = physics::compute_energy(scene.model, state).total() + sim.contact_energy();
  if (!scene.model.softening.empty()) stats.warnings.push_back("softened material: " + scene.model.softening);
  check_plausible(scene, stats);
  return result;
}

namespace {
// Issue 28.4: a run can finish with no numerical fault and still be no thread's motion. Real nylon
// at dt = 0.1 s hung with 29-38% stretch and pin forces of 30-919 N; the explicit scheme at a high
// modulus gained energy. Both are caught here, after the run, from what it measured.
void check_plausible(const Scene& scene, RunStats& stats) {
  std::ostringstream why;
  if (scene.model.breaking_load > 0 && stats.max_tension > scene.model.breaking_load) {
    why << "link " << stats.max_tension_link << " carried " << stats.max_tension << " N, above the material's breaking load of "
        << scene.model.breaking_load << " N (max strain " << stats.max_strain << ")";
  }
  // With every control pinned nothing does work on the thread: its energy can only fall, by damping
  // and contact. The bundled catenary, started off its equilibrium, rises 0.18% while the contact
  // projection settles; a rise past 5% of the larger of the start's and the highest's magnitudes
  // (or 1e-12 J) is the integrator's: the hanging thread at dt = 0.1 s went from 0 to 0.57 J.
  // (energy_max stays at the start for a scene with driven controls.)
  const double scale = std::max({std::abs(stats.energy_start), std::abs(stats.energy_max), 1e-12});
  if (stats.energy_max > stats.energy_start + 0.05 * scale) {
    if (why.tellp() > 0) why << "; and ";
    why << "the energy rose from " << stats.energy_start << " J to " << stats.energy_max << " J with nothing driving the thread";
  }
  if (why.tellp() == 0) return;
  stats.plausible = false;
  stats.warnings.push_back("the result is not a real thread's: " + why.str() + "; at dt = " + std::to_string(scene.dt) +
                           " s the step is too coarse for this material: use a smaller dt (the bundled scenes use 0.001 s), "
                           "the implicit-euler method, or a softened material (docs/scenes.md, \"Limits\")");
}
}  // namespace

nlohmann::json to_json(const RunResult& result, const Scene& scene) {
  nlohmann::json frames = nlohmann::json::array();
  for (const Frame& f : result.frames) {
    nlohmann::json points = nlohmann::json::array();
    for (const auto& p : f.points) points.push_back({p.x(), p.y(), p.z()});
    nlohmann::json forces = nlohmann::json::object();
    for (const auto& [node, force] : f.forces) forces[std::to_string(node)] = {force.x(), force.y(), force.z()};
    nlohmann::json contacts = nlohmann::json::array();
    for (const auto& c : f.contacts) contacts.push_back({c.a, c.b});
    frames.push_back({{"t", f.t}, {"points", points}, {"twist", f.twist}, {"forces", forces}, {"contacts", contacts}});
  }
  const RunStats& s = result.stats;
  nlohmann::json stages = nlohmann::json::object();
  for (int k = 0; k < physics::kStageCount; ++k) stages[std::string(physics::kStageNames[k])] = s.stage_seconds[k];
  nlohmann::json stats = {
      {"steps", s.steps},
      {"substeps", s.substeps},
      {"wall_seconds", s.wall_seconds},
      {"stage_seconds", stages},
      {"max_strain", s.max_strain},
      {"max_tension_N", s.max_tension},
      {"plausible", s.plausible},
      {"min_gap", std::isfinite(s.min_gap) ? nlohmann::json(s.min_gap) : nlohmann::json(nullptr)},
      {"energy", {{"start", s.energy_start}, {"end", s.energy_end}}},
      {"warnings", s.warnings},
      {"completed", s.completed},
      {"integrator", std::string(physics::to_string(scene.options.integrator))},
      {"dt", scene.dt},
      {"stiffness", scene.stiffness_treatment},
  };
  return {{"scene", scene.name}, {"frames", frames}, {"stats", stats}};
}

}  // namespace lapknot::engine
