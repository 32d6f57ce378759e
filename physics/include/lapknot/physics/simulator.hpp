#pragma once
// The thread simulator: one step = a flat list of named, timed stages (style rule 2).
//
//   controls  move control nodes to their new pose (paper section IV, step 1)
//   refit     refit the sphere tree to the links (section III)
//   collide   FindCollision(T, T), then the exact closest points of each candidate pair
//   forces    every enabled force term at the new control pose / old free pose (section IV, step 2);
//             the implicit integrator also assembles its banded matrix here
//   solve     semi-implicit Euler (paper eq. 2) or linearised backward Euler (below)
//   integrate positions and torsion angles from the new velocities
//   project   hard non-penetration of non-adjacent links (below)
//   check     the continuous pass-through check of the sub-step's whole motion (segment_motion.hpp),
//             NaN / blow-up detection (on trouble the state is restored to the step's start), and
//             the force on each control node at the end of the step (the feedback force)
//
// Why two integrators. The paper's semi-implicit Euler is stable only for h * omega_max < 2. Real
// 3-0 nylon over 120 nodes has omega_max ~ 1.3e6 rad/s (stretch), so it needs dt < 1.6 us, i.e.
// 600 steps per 1 kHz haptic tick; bending alone needs dt < 40 us. explicit_stability_limit() gives
// the limit for a model, and the engine refuses or sub-steps a scene past it.
// The implicit integrator is Baraff-Witkin linearised backward Euler: solve
//   (M + h C + h^2 H) dv = h (f(x0, v0) - h H v0)
// with H the PSD stiffness of stretch (tension-aware, clamped), bending (Gauss-Newton) and contact
// (a block-diagonal majorant), and C the damping matrix. In node order the matrix is block-banded
// (3x3 blocks, two blocks either side of the diagonal), so its Cholesky factorisation is O(n). It is unconditionally stable for the linear part, keeps strain
// at its static value (the stretch stiffness is not softened), and has first-order numerical
// damping ~ (h omega)^2 / 2 per step on resolved modes (0.005% per step for a 15 cm thread's first
// swing at 1 kHz). Optional extra Newton iterations solve the nonlinear backward Euler system more
// exactly. Torsion is a separate tridiagonal system (the paper's torsion springs do not depend on
// positions); the twisting force (8) is explicit.
//
// Contact. The exponential force (10) alone cannot keep links apart at haptic dt when an end moves
// at 0.5 m/s (0.5 mm per step: 2.5 diameters). After integration the `project` stage therefore
// enforces a minimum gap (min_gap_fraction * diameter) between every candidate pair of links (the
// candidates come from a sphere tree refit over the links swept through the step). Two crossing
// links are kept on the side they must be on: the side just before they first met in the
// sub-step's straight-line motion, or, when they did not meet, the side they are on after the
// integration (segment_motion.hpp; not the start of the sub-step's side, which is wrong once the
// lines have passed each other beyond the links' ends). The separation is measured along the
// links' common normal with that sign, so a link that tunnelled through another has a negative
// separation and is pushed back. After the projection the whole sub-step is checked again, and
// one that still takes two links through each other is undone and split (issue 30). Where the closest
// points are at a link end (or the links are parallel) the plain distance is used. Corrections are
// mass-weighted; a corrected node loses its velocity against the correction (an inelastic contact). The same Gauss-Seidel
// sweeps also hold every link at the length the solve gave it: without that, a contact correction
// would stretch the stiff links next to it and the next step would spring them back violently;
// with it, the push spreads along the thread as it would in a real inextensible suture.
#include <array>
#include <chrono>
#include <functional>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "lapknot/physics/banded_solver.hpp"
#include "lapknot/physics/block_banded_solver.hpp"
#include "lapknot/physics/forces.hpp"
#include "lapknot/physics/segment_motion.hpp"
#include "lapknot/physics/sphere_tree.hpp"
#include "lapknot/physics/thread_model.hpp"
#include "lapknot/physics/thread_state.hpp"

namespace lapknot::physics {

class Environment;  // environment.hpp: instruments, pad, needle (optional)

enum class Integrator {
  SemiImplicitEuler,  // the paper's eq. (2)
  ImplicitEuler,      // linearised backward Euler (+ optional Newton iterations)
};
std::string_view to_string(Integrator integrator);

// What drives a node this step (paper section IV's control set C).
struct ControlNode {
  enum class Kind {
    Pose,   // position (and torsion, if drives_torsion) set by the caller: pinned or keyframed
    Force,  // a free node with an applied force
  };
  int node = 0;
  Kind kind = Kind::Pose;
  Vec3 position = Vec3::Zero();  // Pose: position at the end of this step
  Vec3 force = Vec3::Zero();     // Force: applied force, N
  bool drives_torsion = false;
  double torsion = 0;            // rad, when drives_torsion
};

struct SimulatorOptions {
  Integrator integrator = Integrator::ImplicitEuler;
  // Implicit only; 1 = linearised backward Euler. More iterations solve the nonlinear backward
  // Euler system: they remove the link lengthening (~angle^2 / 2) that a linearised step leaves
  // where a sharp bend straightens within one step. An iteration that does not reduce the
  // residual is undone and ends the solve.
  int newton_iterations = 1;
  // A step that fails even at its smallest sub-steps is retried once from its start with this many
  // Newton iterations, starting at the smallest sub-step (dt / max_substeps, doubled again while
  // the motion allows; in every scene, also one without self-contact), before it is reported
  // (implicit only; 0 or <= newton_iterations: no retry). A jammed knot with a sharp corner can
  // grow a velocity mode that the linearised step leaves undamped at small sub-steps (issue 30);
  // the nonlinear solve damps it. With an environment attached, its state (grasps, needle,
  // punctures) is restored with the thread's before the retry (Environment::save / restore).
  int retry_newton_iterations = 4;
  int projection_iterations = 16;  // Gauss-Seidel sweeps of the contact projection
  int friction_iterations = 20;    // projected Gauss-Seidel sweeps of the self-friction impulses
  // Adaptive sub-steps (self-contact scenes): a step is split until no two nearby links move
  // more than max_substep_motion diameters relative to each other per sub-step, so that links at
  // the minimum gap (0.7) cannot pass through each other within one sub-step. Control poses are interpolated
  // linearly across the sub-steps. Costs nothing while the thread moves slowly.
  bool adaptive_substeps = true;
  double max_substep_motion = 0.5;
  int max_substeps = 64;
  // A sub-step whose motion takes two links through each other (segment_motion.hpp) is undone and
  // split like one that moves too far, and may go this many times finer than dt / max_substeps.
  int pass_through_splits = 16;
  // The continuous pass-through guard (issue 30; segment_motion.hpp): each candidate pair's side is
  // the one it had before its links first met in the sub-step's motion, and a sub-step whose
  // motion, projection included, still takes two links through each other is split. Off: the
  // side of the start of the sub-step and no check after the projection (what lapknot did before;
  // kept for the benchmark and for the test that shows what the guard prevents).
  bool pass_through_guard = true;
  // The explicit scheme: when true, sub-steps of at most 0.8 x the stability limit are taken;
  // when false a dt above the limit is the caller's responsibility (the engine refuses it).
  bool explicit_auto_substeps = false;
  // Real breakage: after every completed step, the link whose own tension (its stretch force) is
  // highest parts if that tension is past the model's breaking_load (0: never). One link per step;
  // ThreadState::parted lists the parted links, and last_break() says which parted and at what
  // tension. Off: the thread never parts (a study that pulls past the breaking load on purpose).
  bool breakage = true;
  // The overload must last this many completed steps in a row (ThreadState::overload_steps): a
  // real suture parts under a load it carries, while the environment's contact projection can
  // leave one step's geometric peak (one Gauss-Seidel sweep halving a correction link by link
  // along the thread, 31-15-8-4 N) that the next solve relaxes. 3 steps are 3 ms at 1 kHz.
  int breakage_steps = 3;
  // A step that fails, retry included, because the motion stretches a whole link past
  // blowup_strain (50%, beyond any suture's breaking strain: 33% for 3-0 nylon) while breakage
  // is on: that link parts at the step's start and the step is taken again. A jerk too fast for
  // the solver tears the suture, as it would a real one, instead of ending in faults.
  bool tear_on_blowup = true;
  double blowup_strain = 0.5;      // a link stretched past 50% is a numerical blow-up
  double blowup_speed = 1000;      // m/s
};

enum class StepStatus { Ok, NonFinite, BlowUp, SolverFailed };
std::string_view to_string(StepStatus status);

struct StepReport {
  StepStatus status = StepStatus::Ok;
  std::string_view stage;  // where the trouble was seen
  int node = -1;           // first offending node
  int link = -1;           // a blow-up by strain: the link stretched past blowup_strain
  double tension = 0;      // N, that link's tension then
};

// A link that parted in a step (Simulator::last_break()).
struct LinkBreak {
  int link = -1;       // -1: none parted in the last step
  double tension = 0;  // N, the link's stretch force when it parted
  double time = 0;     // s, the state's time at the end of the step
};

// Tension of one link (its stretch force, N; negative in compression).
double link_tension(const ThreadModel& model, const ThreadState& state, int link);

struct Contact {
  int link_a = 0, link_b = 0;
  double s = 0, t = 0;      // closest-point parameters on each link
  Vec3 normal = Vec3::Zero();  // unit, from link a towards link b
  double distance = 0;      // m, between the links' centre lines
  double force = 0;         // N, normal contact force at the start of the step
};

enum Stage : int { kControls, kRefit, kCollide, kForces, kSolve, kFriction, kIntegrate, kProject, kCheck, kStageCount };
constexpr std::array<std::string_view, kStageCount> kStageNames = {
    "controls", "refit", "collide", "forces", "solve", "friction", "integrate", "project", "check"};

struct StageProfile {
  std::array<double, kStageCount> seconds{};  // accumulated wall time per stage
  long steps = 0;       // calls of step()
  long substeps = 0;    // sub-steps taken (>= steps)
  long rejected = 0;    // sub-steps undone and split because they moved too far or passed through
  // Sub-steps accepted although two links passed through each other in them: at the smallest
  // sub-step (SimulatorOptions::max_substeps x pass_through_splits) the split gives up. 0 in every
  // tested case (tests/knots).
  long pass_throughs = 0;
  long retries = 0;     // steps retried with retry_newton_iterations after a failure
  long recovered = 0;   // of those, the ones the retry completed
};

class Simulator {
 public:
  // Allocates every buffer a step needs. The model is copied and constant afterwards.
  Simulator(ThreadModel model, SimulatorOptions options = {});

  const ThreadModel& model() const { return model_; }
  const SimulatorOptions& options() const { return options_; }
  // Optional: objects the thread touches (not owned; nullptr = none, which costs nothing). The
  // environment's hooks run in the collide, forces and project stages of every sub-step.
  void set_environment(Environment* environment) { environment_ = environment; }
  // Optional: called after every accepted sub-step with the state at its end (s.time included), in
  // order; the last call of a step sees the state step() returns. A sub-step that is undone and
  // split, or that fails, is not reported; sub-steps accepted before a failure in the same step
  // are, although step() then undoes them with the rest of the step. The observer sees the state read-only, so the physics runs bit for bit as without one;
  // unset (the default) it costs one test per sub-step. For checks finer than a step (no link
  // passing through another between consecutive sub-steps). A step retried after a failure
  // (SimulatorOptions::retry_newton_iterations) starts again from the step's start, and
  // profile().retries has grown when the retry's first sub-step is reported: an observer that
  // compares consecutive states compares that one with the step's start.
  using SubstepObserver = std::function<void(const ThreadState&)>;
  void set_substep_observer(SubstepObserver observer) { substep_observer_ = std::move(observer); }

  // Advances state by dt. controls may change between steps (the node set too). On failure the
  // state is left as it was at the start of the step and the report says why.
  StepReport step(ThreadState& state, std::span<const ControlNode> controls, double dt);
  int last_substeps() const { return last_substeps_; }

  // Force that the thread (with the node's own weight) exerts on each control node at the end of
  // the last step, in control order: the force fed back to the instrument holding it.
  std::span<const Vec3> control_forces() const { return control_forces_; }
  // Leaf pairs reported by the sphere tree this step, and the contacts (pairs whose centre lines
  // are within one diameter plus the force's range).
  std::span<const LinkPair> collision_pairs() const { return pairs_; }
  std::span<const Contact> contacts() const { return contacts_; }
  // Smallest distance between non-adjacent links found this step (infinity when none is near),
  // in metres between centre lines.
  double min_link_distance() const { return min_link_distance_; }
  // Largest |strain| over the links that are whole, at the end of the last sub-step.
  double max_strain() const { return max_strain_; }
  // The link that parted in the last step (link -1 when none did).
  const LinkBreak& last_break() const { return last_break_; }
  double contact_energy() const { return contact_energy_; }
  const StageProfile& profile() const { return profile_; }
  void reset_profile() { profile_ = {}; }

 private:
  StepReport advance(ThreadState& s, std::span<const ControlNode> controls, double dt);
  StepReport substep(ThreadState& s, std::span<const ControlNode> controls, double h);
  void stage_controls(ThreadState& s, std::span<const ControlNode> controls, double h);
  void fit_leaves(const ThreadState& s, bool swept);
  void stage_collide(const ThreadState& s);
  // stage_forces: every term's force on every node (and the implicit solve's stiffness), one
  // term at a time; node_force: the same elements' forces on one node.
  void stage_forces(const ThreadState& s, std::span<const ControlNode> controls, double h);
  void add_gravity();
  void add_stretch(const ThreadState& s, bool implicit, double h);
  void add_bend(const ThreadState& s, bool implicit, double h);
  void add_twist(const ThreadState& s);
  void add_damping(const ThreadState& s, bool implicit, double h);
  void add_self_contact(const ThreadState& s, bool implicit, double h);
  void add_control_forces(std::span<const ControlNode> controls);
  void add_environment_loads(const ThreadState& s, bool implicit, double h);
  void add_stiffness(const ThreadState& s, int a, int b, const forces::Mat3& k, double h);
  Vec3 node_force(const ThreadState& s, int node) const;
  forces::StretchResult link_stretch(const ThreadState& s, int link) const;
  bool bends(const ThreadState& s, int vertex) const;
  forces::BendResult vertex_bend(const ThreadState& s, int vertex) const;
  Vec3 vertex_twist_coupling(const ThreadState& s, int vertex) const;  // on the vertex's first node
  double link_damping(int link) const;                                 // internal damping, N s/m
  forces::ContactResult contact_push(double distance) const;
  bool stage_solve(ThreadState& s, std::span<const ControlNode> controls, double h);
  bool stage_friction(ThreadState& s, double h);  // false when the system cannot be factorised
  void stage_integrate(ThreadState& s, double h);
  void stage_project(ThreadState& s);
  void find_swept_pairs(const ThreadState& s);
  void measure_pair_motion(const ThreadState& s);
  void choose_projection_sides(const ThreadState& s);
  bool project_contacts(ThreadState& s);  // true when a node moved
  void restore_link_lengths(ThreadState& s);
  void stop_corrected_approach(ThreadState& s);
  void measure_min_link_distance(const ThreadState& s);
  double inverse_mass(int node) const;  // 0 for a control node
  void move_projected(ThreadState& s, int node, const Vec3& dx);
  StepReport stage_check(const ThreadState& s);
  void part_overloaded_link(ThreadState& s);
  void drop_parted_pairs(const ThreadState& s, std::vector<LinkPair>& pairs) const;
  bool newton_refine(ThreadState& s, std::span<const ControlNode> controls, double h);

  ThreadModel model_;
  SimulatorOptions options_;
  int n_ = 0;

  // Workspace (sized once).
  std::vector<Vec3> force_;          // n, N
  std::vector<double> torque_;       // n, N m
  std::vector<Vec3> stiff_times_v_;  // n: H v0 over free nodes (implicit right-hand side)
  std::vector<Vec3> rhs_;            // n: right-hand side, then the velocity change
  std::vector<double> torsion_rhs_;  // n
  BlockBandedSpd system_;            // n x n blocks of 3x3, block half-bandwidth 2
  // Whether system_ holds the factors of the matrix last assembled. Newton iterations re-assemble it
  // at their last iterate without factorising (the iterate may be rejected), and friction needs the
  // factors.
  bool system_factorized_ = false;
  BandedSpd torsion_system_;         // n x n, tridiagonal
  std::vector<char> is_control_;     // n
  std::vector<char> torsion_driven_; // n
  std::vector<Vec3> start_position_, start_velocity_;  // state at the start of the step
  std::vector<double> start_torsion_, start_torsion_rate_;
  std::vector<Vec3> newton_velocity_;  // n, iterate of the nonlinear solve
  std::vector<Vec3> correction_;       // n, position change made by the contact projection
  std::vector<double> link_target_;    // n - 1, link lengths the projection keeps (post-solve)
  SphereTree tree_;
  std::vector<LinkPair> pairs_;
  std::vector<LinkPair> swept_pairs_;
  std::vector<Contact> contacts_;
  struct FrictionContact {
    std::array<int, 4> nodes;     // link a's nodes, then link b's
    std::array<double, 4> w;      // contact point b minus contact point a, per node
    std::array<Vec3, 2> tangent;  // unit, across the contact normal
    double limit;                 // N s: mu F_n h
  };
  std::vector<FrictionContact> friction_;
  void gather_friction_contacts(double h);
  void assemble_delassus_banded();
  void assemble_delassus_lumped();
  void solve_friction_impulses(const ThreadState& s);
  void apply_friction_impulses(ThreadState& s);
  void respond_to_impulses();  // rhs_ = A^-1 rhs_ over the free nodes
  void add_friction_impulse(const FrictionContact& f, int direction, double amount);
  static double friction_slip(const FrictionContact& f, int direction, const Vec3* velocity);
  std::vector<double> delassus_;  // (2K)^2, row-major: tangential slip per unit impulse
  std::vector<Vec3> delassus_columns_;  // BlockBandedSpd::kMaxColumns x n: columns solved together
  std::vector<double> slip_, impulse_;  // 2K each
  struct ProjectionPair {
    int link_a, link_b;
    double side;   // +1 / -1: the side of link a that link b must end on (stage_project)
    bool crossed;  // the integrated motion took the links through each other
  };
  std::vector<ProjectionPair> projection_pairs_;
  bool projection_normal(const ProjectionPair& pair, const Vec3& a0, const Vec3& b0, const Vec3& da, const Vec3& db,
                         const forces::SegmentClosest& c, double gap, Vec3& normal) const;
  std::vector<Vec3> control_forces_;
  double min_link_distance_ = 0;
  double max_strain_ = 0;
  LinkBreak last_break_;
  double contact_energy_ = 0;
  double pair_motion_ = 0;   // largest relative motion of a candidate pair in the last sub-step
  // Whether the last sub-step, from its start to its end, took two links through each other (the
  // check after every projection): such a sub-step is undone and split.
  bool passed_through_ = false;
  LinkMotion pair_motion(const ThreadState& s, int link_a, int link_b) const;
  double meet_distance() const { return 1e-3 * model_.diameter; }
  bool any_pass_through(const ThreadState& s);
  StageProfile profile_;
  // Adaptive sub-stepping.
  std::vector<Vec3> step_position_, step_velocity_;  // state at the start of step()
  std::vector<double> step_torsion_, step_torsion_rate_;
  std::vector<ControlNode> substep_controls_;
  int substeps_hint_ = 1;
  int newton_iterations_ = 1;  // of this attempt at the step (options_.newton_iterations, or the retry's)
  bool retrying_ = false;      // the retry of a failed step: split into sub-steps in every scene
  int last_substeps_ = 0;
  double explicit_dt_max_ = 0;
  Environment* environment_ = nullptr;
  SubstepObserver substep_observer_;
};

}  // namespace lapknot::physics
