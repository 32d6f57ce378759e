// The work-precision and stability study (see study.hpp for the design). The scenes are built in
// code: their shapes are closed-form curves and their controls functions of time, so the study
// needs no data files and a scene change is a code review.
#include "lapknot/study/study.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <numbers>
#include <ostream>
#include <set>
#include <sstream>

#include <time.h>

#include "lapknot/common/error.hpp"

namespace lapknot::study {

using physics::ControlNode;
using physics::ThreadModel;
using physics::ThreadState;
using physics::Vec3;

namespace {

constexpr double kGravity = 9.81;

ControlNode pose(int node, const Vec3& at) {
  ControlNode c;
  c.node = node;
  c.position = at;
  return c;
}

double arc_length(const std::vector<Vec3>& line) {
  double total = 0;
  for (std::size_t k = 1; k < line.size(); ++k) total += (line[k] - line[k - 1]).norm();
  return total;
}

// Hanging chain's first swing mode: x(z) = eps J0(j01 sqrt(z / L)), z measured up from the free end.
std::vector<Vec3> first_mode_shape(double length, double amplitude) {
  constexpr double j01 = 2.40483;
  std::vector<Vec3> shape;
  for (int k = 0; k <= 600; ++k) {
    const double z = length * (1 - k / 600.0);
    shape.push_back(Vec3(amplitude * std::cyl_bessel_j(0, j01 * std::sqrt(z / length)), 0, -(length - z)));
  }
  return shape;
}

// An open overhand knot: a trefoil (sin t + 2 sin 2t, cos t - 2 cos 2t, -sin 3t) opened where its
// projection reaches farthest from the centre (t = pi/3), with straight tails continuing the curve's
// tangent outwards, so that pulling the tails tightens the knot.
std::vector<Vec3> open_trefoil(double scale, double tail_length) {
  const double opening = 0.25, t0 = std::numbers::pi / 3 + opening, t1 = t0 + 2 * std::numbers::pi - 2 * opening;
  const auto curve = [scale](double t) -> Vec3 {
    return Vec3(std::sin(t) + 2 * std::sin(2 * t), std::cos(t) - 2 * std::cos(2 * t), -std::sin(3 * t)) * scale;
  };
  const auto direction = [](double t) -> Vec3 {
    return Vec3(std::cos(t) + 4 * std::cos(2 * t), -std::sin(t) + 4 * std::sin(2 * t), -3 * std::cos(3 * t)).normalized();
  };
  std::vector<Vec3> line;
  constexpr int kTail = 20, kBody = 600;
  for (int k = kTail; k >= 1; --k) line.push_back(curve(t0) - direction(t0) * (tail_length * k / kTail));
  for (int k = 0; k <= kBody; ++k) line.push_back(curve(t0 + (t1 - t0) * k / kBody));
  for (int k = 1; k <= kTail; ++k) line.push_back(curve(t1) + direction(t1) * (tail_length * k / kTail));
  return line;
}

double energy_scale(const ThreadModel& model) { return model.total_mass() * kGravity * model.total_length(); }

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double level_dt(const StudyScene& scene, int level) { return scene.sample_interval / std::ldexp(1.0, level); }

// Finest level whose dt is at most 0.8 x the explicit limit (the margin the simulator itself uses).
int first_explicit_level(const StudyScene& scene, double limit) {
  int level = 0;
  while (level_dt(scene, level) > 0.8 * limit) ++level;
  return level;
}

std::string status_text(const physics::StepReport& report) {
  return std::string(physics::to_string(report.status)) + " at " + std::string(report.stage);
}

}  // namespace

std::string method_name(Method method) {
  switch (method) {
    case Method::Implicit1: return "implicit-1";
    case Method::Implicit2: return "implicit-2";
    case Method::Implicit3: return "implicit-3";
    case Method::SemiImplicit: return "semi-implicit";
  }
  return "?";
}

physics::SimulatorOptions method_options(Method method) {
  physics::SimulatorOptions options;
  options.integrator = method == Method::SemiImplicit ? physics::Integrator::SemiImplicitEuler : physics::Integrator::ImplicitEuler;
  options.newton_iterations = method == Method::Implicit2 ? 2 : method == Method::Implicit3 ? 3 : 1;
  return options;
}

std::string material_name(Material material) { return material == Material::Nylon ? "nylon" : "soft"; }

std::vector<StudyScene> reference_scenes() {
  std::vector<StudyScene> scenes;
  {
    StudyScene s;
    s.name = "swing";
    s.description = "15 cm thread hanging from a pin, released in its first swing mode (2 mm), no damping";
    s.material.length = 0.15;
    s.material.node_count = 120;
    s.self_contact = false;
    s.damping = false;
    s.sample_interval = 0.032;
    s.samples = 16;  // 0.512 s: past three quarters of the 0.646 s period, two end crossings
    s.initial_polyline = first_mode_shape(s.material.length, 2e-3);
    s.controls = [](double, const ThreadState& initial, std::vector<ControlNode>& out) {
      out.assign({pose(0, initial.position[0])});
    };
    scenes.push_back(std::move(s));
  }
  {
    StudyScene s;
    s.name = "whip";
    s.description = "15 cm thread hanging from its held end, which is shaken sideways 1 cm at 10 Hz (0.63 m/s peak)";
    s.material.length = 0.15;
    s.material.node_count = 120;
    s.sample_interval = 0.016;
    s.samples = 8;
    s.initial_polyline = {Vec3(0, 0, 0), Vec3(0, 0, -0.2)};
    s.controls = [](double t, const ThreadState& initial, std::vector<ControlNode>& out) {
      const double sway = 0.01 * std::sin(2 * std::numbers::pi * 10 * t);
      out.assign({pose(0, initial.position[0] + Vec3(sway, 0, 0))});
    };
    scenes.push_back(std::move(s));
  }
  {
    StudyScene s;
    s.name = "knot";
    s.description = "overhand knot (trefoil scale 5 mm, 3 cm tails), both ends pulled apart at 0.15 m/s";
    s.initial_polyline = open_trefoil(0.005, 0.03);
    s.material.length = arc_length(s.initial_polyline);
    s.material.node_count = static_cast<int>(s.material.length / 1.25e-3) + 1;
    s.sample_interval = 0.016;
    s.samples = 8;
    s.controls = [](double t, const ThreadState& initial, std::vector<ControlNode>& out) {
      const Vec3 a = initial.position.front(), b = initial.position.back();
      const Vec3 apart = (a - b).normalized();
      const int last = initial.node_count() - 1;
      out.assign({pose(0, a + apart * 0.15 * t), pose(last, b - apart * 0.15 * t)});
    };
    scenes.push_back(std::move(s));
  }
  {
    StudyScene s;
    s.name = "drape";
    s.description =
        "15 cm thread released level, its middle node pinned: it drapes over the pin (a stand-in for an "
        "instrument shaft; no environment contact exists yet) and its halves swing against each other";
    s.material.length = 0.15;
    s.material.node_count = 121;
    s.sample_interval = 0.032;
    s.samples = 8;
    s.initial_polyline = {Vec3(-0.075, 0, 0), Vec3(0.08, 0, 0)};
    s.controls = [](double, const ThreadState& initial, std::vector<ControlNode>& out) {
      const int middle = initial.node_count() / 2;
      out.assign({pose(middle, initial.position[middle])});
    };
    scenes.push_back(std::move(s));
  }
  return scenes;
}

const StudyScene& find_scene(const std::vector<StudyScene>& scenes, const std::string& name) {
  std::string allowed;
  for (const StudyScene& s : scenes) {
    if (s.name == name) return s;
    allowed += (allowed.empty() ? "" : ", ") + s.name;
  }
  throw InputError("command line", "--scene", "unknown scene '" + name + "' (allowed: " + allowed + ")");
}

ThreadModel scene_model(const StudyScene& scene, Material material) {
  physics::ThreadMaterial m = scene.material;
  if (material == Material::Soft) m.stiffness_scale = kSoftStiffnessScale;
  ThreadModel model = physics::make_model(m);
  model.terms.self_contact = scene.self_contact;
  model.terms.contact_projection = scene.self_contact;
  model.terms.damping = scene.damping;
  return model;
}

Trajectory run_scene(const StudyScene& scene, Material material, Method method, int level, int samples) {
  const ThreadModel model = scene_model(scene, material);
  physics::Simulator sim(model, method_options(method));
  ThreadState state = physics::make_state_along(model, scene.initial_polyline);
  const ThreadState initial = state;
  const double dt = level_dt(scene, level);
  const long per_sample = std::lround(std::ldexp(1.0, level));
  const long steps = per_sample * (samples > 0 ? samples : scene.samples);
  Trajectory out;
  const physics::EnergyBreakdown e0 = physics::compute_energy(model, state);
  out.initial_energy = e0.total();
  out.energy_scale = energy_scale(model) + e0.stretch + e0.bend + e0.twist;
  out.min_gap = std::numeric_limits<double>::infinity();
  std::vector<ControlNode> controls;
  const int last = model.node_count - 1;
  double previous_side = state.position[last].x() - state.position[0].x();
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = thread_cpu_seconds();
  for (long k = 1; k <= steps; ++k) {
    const double t = k * dt;
    scene.controls(t, initial, controls);
    const physics::StepReport report = sim.step(state, controls, dt);
    if (report.status != physics::StepStatus::Ok) {
      out.status = status_text(report);
      break;
    }
    ++out.steps;
    out.substeps += sim.last_substeps();
    out.max_strain = std::max(out.max_strain, sim.max_strain());
    if (scene.self_contact) out.min_gap = std::min(out.min_gap, sim.min_link_distance() / model.diameter);
    const double side = state.position[last].x() - state.position[0].x();
    if ((side > 0) != (previous_side > 0)) {
      // Linear interpolation of the crossing inside the step.
      out.end_crossings.push_back(t - dt * side / (side - previous_side));
    }
    previous_side = side;
    if (k % per_sample == 0) {
      out.positions.push_back(state.position);
      out.energy.push_back(physics::compute_energy(model, state).total() + sim.contact_energy());
    }
  }
  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.cpu_seconds = thread_cpu_seconds() - cpu_start;
  for (const auto& frame : out.positions)
    for (const Vec3& x : frame)
      if (!x.allFinite()) out.status = "non-finite output";
  return out;
}

namespace {

RunRow compare(const StudyScene& scene, Material material, Method method, int level, const Trajectory& run,
               const Trajectory& reference) {
  RunRow row;
  row.scene = scene.name;
  row.material = material_name(material);
  row.method = method_name(method);
  row.dt = level_dt(scene, level);
  row.steps = run.steps;
  row.status = run.status;
  row.wall_per_sim_second = run.steps > 0 ? run.wall_seconds / (run.steps * row.dt) : 0;
  row.cpu_per_sim_second = run.steps > 0 ? run.cpu_seconds / (run.steps * row.dt) : 0;
  row.max_strain = run.max_strain;
  row.strain_error = std::abs(run.max_strain - reference.max_strain);
  row.min_gap = run.min_gap;
  const double scale = reference.energy_scale;
  if (run.positions.size() != reference.positions.size()) {
    row.rms_error = row.max_error = row.energy_error = std::numeric_limits<double>::quiet_NaN();
    row.energy_drift = std::numeric_limits<double>::quiet_NaN();
    return row;
  }
  double sum = 0, worst = 0, energy_worst = 0;
  long count = 0;
  for (std::size_t s = 0; s < run.positions.size(); ++s) {
    for (std::size_t i = 0; i < run.positions[s].size(); ++i) {
      const double e = (run.positions[s][i] - reference.positions[s][i]).norm();
      sum += e * e;
      worst = std::max(worst, e);
      ++count;
    }
    energy_worst = std::max(energy_worst, std::abs(run.energy[s] - reference.energy[s]));
  }
  row.rms_error = std::sqrt(sum / std::max<long>(1, count));
  row.max_error = worst;
  row.energy_error = energy_worst / scale;
  row.energy_drift = run.energy.empty() ? 0 : (run.energy.back() - run.initial_energy) / scale;
  return row;
}

// Period of the free end's swing from its crossings of the pin's vertical (half a period apart).
double measured_period(const std::vector<double>& crossings) {
  if (crossings.size() < 2) return 0;
  return 2 * (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
}

std::string format_number(double v, int digits = 3) {
  std::ostringstream s;
  s << std::setprecision(digits) << v;
  return s.str();
}

}  // namespace

StudyPlan quick_plan() {
  StudyPlan plan;
  plan.quick = true;
  plan.scenes = {"swing"};
  plan.samples = 8;  // 0.256 s of the swing
  plan.implicit_coarsest = 5;
  plan.implicit_finest = 7;
  plan.reference_level = 9;
  plan.explicit_levels = 2;
  plan.explicit_on_nylon = false;
  return plan;
}

StudyResult run_study(const StudyPlan& plan) {
  const std::vector<StudyScene> all = reference_scenes();
  std::vector<StudyScene> chosen;
  if (plan.scenes.empty()) chosen = all;
  for (const std::string& name : plan.scenes) chosen.push_back(find_scene(all, name));
  if (plan.node_count > 0)
    for (StudyScene& s : chosen) s.material.node_count = plan.node_count;
  StudyResult result;
  for (const StudyScene& scene_copy : chosen) {
    const StudyScene* scene = &scene_copy;
    SceneSummary summary;
    summary.scene = scene->name;
    summary.description = scene->description;
    for (Material material : {Material::Nylon, Material::Soft}) {
      const ThreadModel model = scene_model(*scene, material);
      const double limit = physics::explicit_stability_limit(model).dt_max;
      (material == Material::Nylon ? summary.explicit_limit_nylon : summary.explicit_limit_soft) = limit;
      const int explicit_first = first_explicit_level(*scene, limit);
      const bool run_explicit = material == Material::Soft || (plan.explicit_on_nylon && scene->name == "swing");
      const int explicit_levels = material == Material::Soft ? plan.explicit_levels : 1;
      // The reference: the explicit scheme at a quarter of its finest dt where it runs (it is the
      // cheapest per step and converges to the same solution), else implicit-3 at reference_level.
      const bool explicit_reference = material == Material::Soft;
      const Method reference_method = explicit_reference ? Method::SemiImplicit : Method::Implicit3;
      const int reference_level = explicit_reference ? explicit_first + explicit_levels + 1 : plan.reference_level;
      if (plan.progress)
        *plan.progress << scene->name << " / " << material_name(material) << ": reference " << method_name(reference_method)
                       << " at dt " << level_dt(*scene, reference_level) << " s\n";
      const Trajectory reference = run_scene(*scene, material, reference_method, reference_level, plan.samples);
      if (reference.status != "ok")
        throw std::runtime_error("study: the reference run of " + scene->name + " failed: " + reference.status);
      summary.reference += (summary.reference.empty() ? "" : "; ") + material_name(material) + ": " +
                           method_name(reference_method) + " at dt = " + format_number(level_dt(*scene, reference_level) * 1e6) +
                           " us";
      if (scene->name == "swing" && material == Material::Nylon && reference.end_crossings.size() >= 2) {
        const double omega = 2.40483 / 2 * std::sqrt(kGravity / scene->material.length);
        const double period = measured_period(reference.end_crossings);
        summary.closed_form = "first-mode period: reference " + format_number(period, 5) + " s, closed form 2 pi / ((j01 / 2) sqrt(g / L)) = " +
                              format_number(2 * std::numbers::pi / omega, 5) + " s (" +
                              format_number(100 * (period * omega / (2 * std::numbers::pi) - 1), 2) + "%, the discretisation and finite-amplitude error of the model itself)";
      }
      std::vector<std::pair<Method, std::vector<int>>> series;
      std::vector<int> implicit_levels;
      for (int l = plan.implicit_coarsest; l <= plan.implicit_finest; ++l) implicit_levels.push_back(l);
      for (Method m : {Method::Implicit1, Method::Implicit2, Method::Implicit3}) series.push_back({m, implicit_levels});
      if (run_explicit) {
        std::vector<int> levels;
        for (int l = 0; l < explicit_levels; ++l) levels.push_back(explicit_first + l);
        series.push_back({Method::SemiImplicit, levels});
      }
      for (const auto& [method, levels] : series) {
        double previous_error = 0;
        for (int level : levels) {
          if (plan.progress)
            *plan.progress << "  " << method_name(method) << " dt " << level_dt(*scene, level) << " s" << std::endl;
          const Trajectory run = run_scene(*scene, material, method, level, plan.samples);
          RunRow row = compare(*scene, material, method, level, run, reference);
          if (previous_error > 0 && row.rms_error > 0) row.order = std::log2(previous_error / row.rms_error);
          previous_error = row.status == "ok" ? row.rms_error : 0;
          result.rows.push_back(row);
        }
      }
    }
    result.scenes.push_back(summary);
  }
  return result;
}

StabilityPlan quick_stability_plan() {
  StabilityPlan plan;
  plan.node_counts = {120};
  plan.youngs_moduli = {1e6, 1e8, 3e9};
  plan.dts = {1e-5, 1e-4, 1e-3};
  plan.methods = {Method::Implicit1, Method::SemiImplicit};
  plan.duration = 0.01;
  plan.min_steps = 50;
  plan.max_steps = 200;
  return plan;
}

std::vector<StabilityCell> run_stability_map(const StabilityPlan& plan) {
  std::vector<StabilityCell> cells;
  const double tilt = 20 * std::numbers::pi / 180;
  for (int nodes : plan.node_counts) {
    for (double youngs : plan.youngs_moduli) {
      physics::ThreadMaterial material;
      material.node_count = nodes;
      material.youngs_modulus = youngs;
      ThreadModel model = physics::make_model(material);
      model.terms.self_contact = false;
      model.terms.contact_projection = false;
      const double limit = physics::explicit_stability_limit(model).dt_max;
      const double scale = energy_scale(model);
      for (Method method : plan.methods) {
        physics::SimulatorOptions options = method_options(method);
        for (double dt : plan.dts) {
          if (plan.progress) *plan.progress << nodes << " nodes, E " << youngs << " Pa, " << method_name(method) << ", dt " << dt << " s" << std::endl;
          physics::Simulator sim(model, options);
          ThreadState state = physics::make_straight_state(model, Vec3::Zero(), Vec3(std::sin(tilt), 0, -std::cos(tilt)));
          const std::vector<ControlNode> controls = {pose(0, Vec3::Zero())};
          const double e0 = physics::compute_energy(model, state).total();
          StabilityCell cell;
          cell.nodes = nodes;
          cell.youngs_modulus = youngs;
          cell.dt = dt;
          cell.method = method_name(method);
          cell.explicit_limit = limit;
          cell.reason = "stable";
          const long steps = std::clamp<long>(std::lround(plan.duration / dt), plan.min_steps, plan.max_steps);
          for (long k = 0; k < steps; ++k) {
            const physics::StepReport report = sim.step(state, controls, dt);
            if (report.status != physics::StepStatus::Ok) {
              cell.reason = std::string(physics::to_string(report.status));
              break;
            }
            ++cell.steps;
            cell.max_strain = std::max(cell.max_strain, sim.max_strain());
            const double e = physics::compute_energy(model, state).total();
            if (!std::isfinite(e)) {
              cell.reason = "non-finite";
              break;
            }
            cell.energy_growth = std::max(cell.energy_growth, (e - e0) / scale);
          }
          if (cell.reason == "stable" && cell.max_strain >= 0.01) cell.reason = "strain";
          if (cell.reason == "stable" && cell.energy_growth > 0.01) cell.reason = "energy";
          cell.stable = cell.reason == "stable";
          cells.push_back(cell);
        }
      }
    }
  }
  return cells;
}

// ---- writers ------------------------------------------------------------------------------------

std::string study_csv(const StudyResult& result) {
  std::ostringstream o;
  o << std::setprecision(6);
  o << "scene,material,method,dt_s,steps,status,wall_s_per_sim_s,rms_error_m,max_error_m,order,max_strain,strain_error,"
       "energy_drift,energy_error,min_gap_diameters,cpu_s_per_sim_s\n";
  for (const RunRow& r : result.rows) {
    o << r.scene << ',' << r.material << ',' << r.method << ',' << r.dt << ',' << r.steps << ',' << r.status << ','
      << r.wall_per_sim_second << ',' << r.rms_error << ',' << r.max_error << ',' << r.order << ',' << r.max_strain << ','
      << r.strain_error << ',' << r.energy_drift << ',' << r.energy_error << ',' << r.min_gap << ',' << r.cpu_per_sim_second << '\n';
  }
  return o.str();
}

namespace {

const char* const kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};

struct LogAxis {
  double lo = 0, hi = 0;  // decades (floor / ceil of log10 of the data range)
  void fit(double a, double b) {
    lo = std::floor(std::log10(a));
    hi = std::ceil(std::log10(b));
    if (hi <= lo) hi = lo + 1;
  }
  double map(double v, double pixel_lo, double pixel_hi) const {
    return pixel_lo + (std::log10(v) - lo) / (hi - lo) * (pixel_hi - pixel_lo);
  }
};

}  // namespace

std::string study_svg(const StudyResult& result, const std::string& scene) {
  // Series: one polyline per method and material, points in order of decreasing dt.
  std::map<std::string, std::vector<std::pair<double, double>>> series;
  std::vector<std::string> order;
  double xmin = 1e300, xmax = 0, ymin = 1e300, ymax = 0;
  for (const RunRow& r : result.rows) {
    if (r.scene != scene || r.status != "ok" || !(r.rms_error > 0) || !(r.cpu_per_sim_second > 0)) continue;
    const std::string key = r.method + " (" + r.material + ")";
    if (!series.count(key)) order.push_back(key);
    series[key].push_back({r.cpu_per_sim_second, r.rms_error});
    xmin = std::min(xmin, r.cpu_per_sim_second), xmax = std::max(xmax, r.cpu_per_sim_second);
    ymin = std::min(ymin, r.rms_error), ymax = std::max(ymax, r.rms_error);
  }
  const double width = 720, height = 480, left = 80, right = 200, top = 40, bottom = 60;
  std::ostringstream o;
  o << std::setprecision(5);
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<text x=\"" << left << "\" y=\"24\" font-size=\"15\">" << scene << ": RMS node position error against run time</text>\n";
  if (series.empty()) {
    o << "<text x=\"" << left << "\" y=\"100\">no successful runs</text>\n</svg>\n";
    return o.str();
  }
  LogAxis x, y;
  x.fit(xmin, xmax);
  y.fit(ymin, ymax);
  const double px0 = left, px1 = width - right, py0 = height - bottom, py1 = top;
  o << "<rect x=\"" << px0 << "\" y=\"" << py1 << "\" width=\"" << px1 - px0 << "\" height=\"" << py0 - py1
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  for (double d = x.lo; d <= x.hi; ++d) {
    const double px = x.map(std::pow(10, d), px0, px1);
    o << "<line x1=\"" << px << "\" y1=\"" << py0 << "\" x2=\"" << px << "\" y2=\"" << py1 << "\" stroke=\"#ddd\"/>\n";
    o << "<text x=\"" << px << "\" y=\"" << py0 + 18 << "\" text-anchor=\"middle\">1e" << d << "</text>\n";
  }
  for (double d = y.lo; d <= y.hi; ++d) {
    const double py = y.map(std::pow(10, d), py0, py1);
    o << "<line x1=\"" << px0 << "\" y1=\"" << py << "\" x2=\"" << px1 << "\" y2=\"" << py << "\" stroke=\"#ddd\"/>\n";
    o << "<text x=\"" << px0 - 6 << "\" y=\"" << py + 4 << "\" text-anchor=\"end\">1e" << d << "</text>\n";
  }
  o << "<text x=\"" << (px0 + px1) / 2 << "\" y=\"" << height - 16 << "\" text-anchor=\"middle\">run time: thread CPU s per simulated s (one thread)</text>\n";
  o << "<text x=\"18\" y=\"" << (py0 + py1) / 2 << "\" transform=\"rotate(-90 18 " << (py0 + py1) / 2
    << ")\" text-anchor=\"middle\">RMS position error, m</text>\n";
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::string& key = order[k];
    const char* colour = kColours[k % std::size(kColours)];
    o << "<polyline class=\"series\" data-series=\"" << key << "\" fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\" points=\"";
    for (const auto& [wx, wy] : series[key]) o << x.map(wx, px0, px1) << ',' << y.map(wy, py0, py1) << ' ';
    o << "\"/>\n";
    for (const auto& [wx, wy] : series[key])
      o << "<circle cx=\"" << x.map(wx, px0, px1) << "\" cy=\"" << y.map(wy, py0, py1) << "\" r=\"3\" fill=\"" << colour << "\"/>\n";
    const double ly = top + 20 + 20 * static_cast<double>(k);
    o << "<line x1=\"" << px1 + 12 << "\" y1=\"" << ly << "\" x2=\"" << px1 + 36 << "\" y2=\"" << ly << "\" stroke=\"" << colour
      << "\" stroke-width=\"2\"/>\n";
    o << "<text x=\"" << px1 + 42 << "\" y=\"" << ly + 4 << "\">" << key << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

std::string study_markdown(const StudyResult& result) {
  std::ostringstream o;
  o << std::setprecision(3);
  for (const SceneSummary& s : result.scenes) {
    o << "### " << s.scene << "\n\n" << s.description << ".\n\n";
    o << "Explicit stability limit: nylon " << format_number(s.explicit_limit_nylon * 1e6) << " us, soft "
      << format_number(s.explicit_limit_soft * 1e6) << " us. Reference: " << s.reference << ".\n";
    if (!s.closed_form.empty()) o << "Closed form: " << s.closed_form << ".\n";
    o << "\n| material | method | dt (us) | CPU s / sim s | wall s / sim s | RMS error (m) | max error (m) | order | max strain | "
         "energy drift | energy error | min gap (d) | status |\n";
    o << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n";
    for (const RunRow& r : result.rows) {
      if (r.scene != s.scene) continue;
      o << "| " << r.material << " | " << r.method << " | " << format_number(r.dt * 1e6) << " | " << r.cpu_per_sim_second << " | "
        << r.wall_per_sim_second << " | "
        << r.rms_error << " | " << r.max_error << " | " << (r.order != 0 ? format_number(r.order, 2) : std::string("")) << " | "
        << r.max_strain << " | " << r.energy_drift << " | " << r.energy_error << " | "
        << (std::isfinite(r.min_gap) ? format_number(r.min_gap) : std::string("-")) << " | " << r.status << " |\n";
    }
    // Fastest run per error budget, per material (each material has its own reference).
    o << "\nFastest run within an RMS error budget (against the reference of the same material):\n\n"
         "| budget (m) | material | method | dt (us) | CPU s / sim s | RMS error (m) |\n|---:|---|---|---:|---:|---:|\n";
    for (double budget : {1e-3, 1e-4, 1e-5, 1e-6}) {
      for (const char* material : {"nylon", "soft"}) {
        const RunRow* best = nullptr;
        for (const RunRow& r : result.rows)
          if (r.scene == s.scene && r.material == material && r.status == "ok" && r.rms_error <= budget &&
              (!best || r.cpu_per_sim_second < best->cpu_per_sim_second))
            best = &r;
        o << "| " << budget << " | " << material << " | ";
        if (best)
          o << best->method << " | " << format_number(best->dt * 1e6) << " | " << best->cpu_per_sim_second << " | " << best->rms_error << " |\n";
        else
          o << "none | | | |\n";
      }
    }
    o << "\n";
  }
  return o.str();
}

std::string stability_csv(const std::vector<StabilityCell>& cells) {
  std::ostringstream o;
  o << std::setprecision(6);
  o << "nodes,youngs_modulus_pa,dt_s,method,stable,reason,max_strain,energy_growth,explicit_limit_s,steps\n";
  for (const StabilityCell& c : cells)
    o << c.nodes << ',' << c.youngs_modulus << ',' << c.dt << ',' << c.method << ',' << (c.stable ? 1 : 0) << ',' << c.reason << ','
      << c.max_strain << ',' << c.energy_growth << ',' << c.explicit_limit << ',' << c.steps << '\n';
  return o.str();
}

namespace {

struct GridAxes {
  std::vector<std::string> methods;
  std::vector<int> nodes;
  std::vector<double> youngs, dts;
};

GridAxes grid_axes(const std::vector<StabilityCell>& cells) {
  GridAxes g;
  std::set<double> youngs, dts;
  for (const StabilityCell& c : cells) {
    if (std::find(g.methods.begin(), g.methods.end(), c.method) == g.methods.end()) g.methods.push_back(c.method);
    if (std::find(g.nodes.begin(), g.nodes.end(), c.nodes) == g.nodes.end()) g.nodes.push_back(c.nodes);
    youngs.insert(c.youngs_modulus);
    dts.insert(c.dt);
  }
  g.youngs.assign(youngs.begin(), youngs.end());
  g.dts.assign(dts.begin(), dts.end());
  return g;
}

const StabilityCell* find_cell(const std::vector<StabilityCell>& cells, int nodes, const std::string& method, double youngs, double dt) {
  for (const StabilityCell& c : cells)
    if (c.nodes == nodes && c.method == method && c.youngs_modulus == youngs && c.dt == dt) return &c;
  return nullptr;
}

std::string short_reason(const std::string& reason) {
  if (reason == "stable") return "";
  if (reason == "non-finite") return "NaN";
  if (reason == "blow-up") return "B";
  if (reason == "solver-failed") return "F";
  if (reason == "strain") return "S";
  if (reason == "energy") return "E";
  return reason.substr(0, 2);
}

}  // namespace

std::string stability_svg(const std::vector<StabilityCell>& cells) {
  const GridAxes g = grid_axes(cells);
  const double cell = 34, panel_left = 70, panel_gap = 40, top = 60;
  const double panel_w = cell * static_cast<double>(g.youngs.size()), panel_h = cell * static_cast<double>(g.dts.size());
  const double width = panel_left + (panel_w + panel_gap) * static_cast<double>(g.methods.size()) + 20;
  const double height = top + (panel_h + 80) * static_cast<double>(g.nodes.size()) + 40;
  std::ostringstream o;
  o << std::setprecision(4);
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" font-family=\"sans-serif\" font-size=\"10\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<text x=\"10\" y=\"20\" font-size=\"14\">Stability map: green stable; red failed (B blow-up, NaN, F solver, "
       "S strain &gt; 1%, E energy growth). Dot: dt below the predicted explicit limit.</text>\n";
  for (std::size_t n = 0; n < g.nodes.size(); ++n) {
    const double y0 = top + (panel_h + 80) * static_cast<double>(n);
    for (std::size_t m = 0; m < g.methods.size(); ++m) {
      const double x0 = panel_left + (panel_w + panel_gap) * static_cast<double>(m);
      o << "<g class=\"panel\" data-method=\"" << g.methods[m] << "\" data-nodes=\"" << g.nodes[n] << "\">\n";
      o << "<text x=\"" << x0 << "\" y=\"" << y0 - 8 << "\" font-size=\"12\">" << g.methods[m] << ", " << g.nodes[n] << " nodes</text>\n";
      for (std::size_t i = 0; i < g.youngs.size(); ++i) {
        for (std::size_t j = 0; j < g.dts.size(); ++j) {
          const StabilityCell* c = find_cell(cells, g.nodes[n], g.methods[m], g.youngs[i], g.dts[j]);
          const double cx = x0 + cell * static_cast<double>(i), cy = y0 + cell * static_cast<double>(j);
          const char* fill = !c ? "#eee" : c->stable ? "#7fc97f" : "#e5645a";
          o << "<rect x=\"" << cx << "\" y=\"" << cy << "\" width=\"" << cell - 1 << "\" height=\"" << cell - 1 << "\" fill=\"" << fill << "\"/>\n";
          if (c && !c->stable)
            o << "<text x=\"" << cx + cell / 2 << "\" y=\"" << cy + cell / 2 + 3 << "\" text-anchor=\"middle\">" << short_reason(c->reason) << "</text>\n";
          if (c && c->dt <= c->explicit_limit)
            o << "<circle cx=\"" << cx + cell - 7 << "\" cy=\"" << cy + 7 << "\" r=\"2.5\" fill=\"black\"/>\n";
        }
      }
      for (std::size_t i = 0; i < g.youngs.size(); ++i)
        o << "<text x=\"" << x0 + cell * (static_cast<double>(i) + 0.5) << "\" y=\"" << y0 + panel_h + 12 << "\" text-anchor=\"middle\">"
          << format_number(g.youngs[i] / 1e6, 2) << "</text>\n";
      o << "<text x=\"" << x0 + panel_w / 2 << "\" y=\"" << y0 + panel_h + 26 << "\" text-anchor=\"middle\">Young's modulus, MPa</text>\n";
      if (m == 0) {
        for (std::size_t j = 0; j < g.dts.size(); ++j)
          o << "<text x=\"" << x0 - 4 << "\" y=\"" << y0 + cell * (static_cast<double>(j) + 0.5) + 3 << "\" text-anchor=\"end\">"
            << format_number(g.dts[j] * 1e6, 2) << " us</text>\n";
      }
      o << "</g>\n";
    }
  }
  o << "</svg>\n";
  return o.str();
}

std::string stability_markdown(const std::vector<StabilityCell>& cells) {
  const GridAxes g = grid_axes(cells);
  std::ostringstream o;
  for (int nodes : g.nodes) {
    for (const std::string& method : g.methods) {
      o << "**" << method << ", " << nodes << " nodes** (rows dt, columns Young's modulus; `ok` stable, else why it failed; "
           "`*` dt below the predicted explicit limit, given in the last row)\n\n| dt \\ E |";
      for (double e : g.youngs) o << ' ' << format_number(e / 1e6, 2) << " MPa |";
      o << "\n|---|";
      for (std::size_t i = 0; i < g.youngs.size(); ++i) o << "---|";
      o << '\n';
      for (double dt : g.dts) {
        o << "| " << format_number(dt * 1e6, 2) << " us |";
        for (double e : g.youngs) {
          const StabilityCell* c = find_cell(cells, nodes, method, e, dt);
          o << ' ' << (!c ? "" : c->stable ? "ok" : c->reason) << (c && dt <= c->explicit_limit ? "*" : "") << " |";
        }
        o << '\n';
      }
      o << "| limit |";
      for (double e : g.youngs) {
        double limit = 0;
        for (const StabilityCell& c : cells)
          if (c.nodes == nodes && c.youngs_modulus == e) limit = c.explicit_limit;
        o << ' ' << format_number(limit * 1e6, 2) << " us |";
      }
      o << "\n\n";
    }
  }
  return o.str();
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary);
  if (!file) throw InputError(path, "", "cannot open for writing");
  file << text;
  if (!file.flush()) throw InputError(path, "", "write failed");
}

}  // namespace lapknot::study
