#pragma once
// The work-precision and stability study (issue 8): how accurate each integrator is for the wall
// time it costs, and where each one stops being stable.
//
// Work-precision. A reference scene is a thread, its initial shape and a control schedule (which
// nodes are held or pushed, as a function of time). Every run of a scene uses dt = interval / 2^k
// for a sample interval common to the scene, so all runs pass exactly through the same sample
// times and can be compared node by node without interpolation. The error of a run is measured
// against a reference run of the same scene and material at a much smaller dt (the study says
// which one it used). Material variants: real 3-0 nylon, and a softened nylon (stiffness x 1e-3)
// on which the paper's explicit scheme can run at tens of microseconds.
//
// Stability. A thread pinned at one end is released 20 degrees from the vertical; a cell (Young's
// modulus, dt, node count, method) is stable when every step reports Ok, nothing is NaN, the
// largest strain stays below 1% and the total energy never rises above its start by more than 1%
// of the thread's weight times its length (nothing does work on the thread: the pin is still).
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "lapknot/physics/simulator.hpp"

namespace lapknot::study {

enum class Method { Implicit1, Implicit2, Implicit3, SemiImplicit };
std::string method_name(Method method);  // "implicit-1", ..., "semi-implicit"
physics::SimulatorOptions method_options(Method method);

enum class Material { Nylon, Soft };
std::string material_name(Material material);  // "nylon", "soft"
inline constexpr double kSoftStiffnessScale = 1e-3;

// One reference scene. controls(t, initial, out) fills the controls for the step that ends at t.
struct StudyScene {
  std::string name;
  std::string description;
  physics::ThreadMaterial material;  // nylon; the soft variant scales its stiffness
  bool self_contact = true;
  bool damping = true;
  double sample_interval = 0.032;    // s; every dt divides it by a power of two
  int samples = 10;                  // sample times: interval, 2 interval, ..., samples * interval
  std::vector<physics::Vec3> initial_polyline;
  std::function<void(double t, const physics::ThreadState& initial, std::vector<physics::ControlNode>& out)> controls;
  double duration() const { return sample_interval * samples; }
};

// swing (hanging thread in its first mode, no damping), whip (held end shaken at 10 Hz),
// knot (overhand knot pulled tight), drape (thread draped over a pinned middle node and swinging).
std::vector<StudyScene> reference_scenes();
const StudyScene& find_scene(const std::vector<StudyScene>& scenes, const std::string& name);  // InputError

physics::ThreadModel scene_model(const StudyScene& scene, Material material);

// What one run records at the sample times and over all its steps.
struct Trajectory {
  std::vector<std::vector<physics::Vec3>> positions;  // per sample time, per node
  std::vector<double> energy;                          // per sample time, J
  double initial_energy = 0;
  double energy_scale = 0;   // J: m g L + initial stretch, bend and twist energy
  double max_strain = 0;
  double min_gap = 0;        // smallest non-adjacent link distance / diameter (inf: none near)
  std::string status = "ok";  // or the step status and stage that stopped the run
  double wall_seconds = 0;
  double cpu_seconds = 0;    // this thread's CPU time: the wall time an idle core would take
  long steps = 0;
  long substeps = 0;
  std::vector<double> end_crossings;  // times the last node crosses the first node's vertical, x
};
// dt = interval / 2^level; samples 0: the scene's own count.
Trajectory run_scene(const StudyScene& scene, Material material, Method method, int level, int samples = 0);

struct RunRow {
  std::string scene, material, method;
  double dt = 0;
  long steps = 0;
  std::string status;
  double wall_per_sim_second = 0;  // s of wall clock per simulated s, one thread
  // s of this thread's CPU time per simulated s: what the plots and budget tables use, because on
  // a shared machine the wall clock also counts other processes' time slices.
  double cpu_per_sim_second = 0;
  double rms_error = 0;            // m, node positions at the sample times against the reference
  double max_error = 0;            // m
  double max_strain = 0;
  double strain_error = 0;         // |max strain - reference max strain|
  // Energies relative to the energy the scene can exchange: m g L plus the initial elastic energy.
  double energy_drift = 0;         // (E(end) - E(0)) / scale
  double energy_error = 0;         // max over samples |E - E_ref| / scale
  double min_gap = 0;              // diameters
  double order = 0;                // log2(error(2 dt) / error(dt)); 0 for the coarsest dt of a series
};

struct StudyPlan {
  std::vector<std::string> scenes;  // empty: all
  bool quick = false;               // fewer dt levels (CI)
  // Levels (dt = interval / 2^level) for the implicit methods and the reference.
  int implicit_coarsest = 3, implicit_finest = 9;
  int reference_level = 12;
  int samples = 0;                  // sample times per scene; 0: each scene's own
  int node_count = 0;               // nodes per thread; 0: each scene's own (fewer: a cheaper study)
  int explicit_levels = 3;          // levels of the explicit scheme below its stability limit
  bool explicit_on_nylon = true;    // the real-material explicit run (slow: ~1 us steps); swing only
  std::ostream* progress = nullptr;
};
StudyPlan quick_plan();

struct SceneSummary {
  std::string scene, description, reference;  // how the reference was made
  double explicit_limit_nylon = 0, explicit_limit_soft = 0;
  std::string closed_form;  // a comparison with a closed form, when the scene has one
};
struct StudyResult {
  std::vector<RunRow> rows;
  std::vector<SceneSummary> scenes;
};
StudyResult run_study(const StudyPlan& plan);

// Stability map.
struct StabilityPlan {
  std::vector<int> node_counts = {120, 1000};
  std::vector<double> youngs_moduli = {1e6, 3e6, 1e7, 3e7, 1e8, 3e8, 1e9, 3e9, 1e10};
  std::vector<double> dts = {1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 2e-3, 5e-3};
  std::vector<Method> methods = {Method::Implicit1, Method::Implicit3, Method::SemiImplicit};
  double duration = 0.05;  // s simulated per cell, at least min_steps and at most max_steps steps
  int min_steps = 100, max_steps = 1000;
  std::ostream* progress = nullptr;
};
StabilityPlan quick_stability_plan();
struct StabilityCell {
  int nodes = 0;
  double youngs_modulus = 0, dt = 0;
  std::string method;
  bool stable = false;
  std::string reason;  // "stable", "non-finite", "blow-up", "solver-failed", "strain", "energy"
  double max_strain = 0;
  double energy_growth = 0;   // max (E - E0) / (m g L)
  double explicit_limit = 0;  // s, explicit_stability_limit of the model
  long steps = 0;
};
std::vector<StabilityCell> run_stability_map(const StabilityPlan& plan);

// Writers. Each returns the text; write_file writes it (InputError naming the path on failure).
std::string study_csv(const StudyResult& result);
std::string study_svg(const StudyResult& result, const std::string& scene);  // error vs run time, log-log
std::string study_markdown(const StudyResult& result);
std::string stability_csv(const std::vector<StabilityCell>& cells);
std::string stability_svg(const std::vector<StabilityCell>& cells);  // one grid per method and node count
std::string stability_markdown(const std::vector<StabilityCell>& cells);
void write_file(const std::string& path, const std::string& text);

}  // namespace lapknot::study
