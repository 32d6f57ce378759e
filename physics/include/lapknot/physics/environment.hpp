#pragma once
// The world the thread meets: up to two instruments, a tissue pad, a curved needle and the stitch
// through the pad (issue 4). One Environment per scene; physics knows nothing of devices, so the
// caller poses the instruments every tick.
//
// A tick (Environment::step does all of it):
//   1. set_instrument_pose() for each instrument;
//   2. update(): grasps and releases, the needle (carried by its instrument, or integrated as a free
//      rigid body with the thread force of the previous step), new punctures; returns the control
//      nodes the environment adds (grasped nodes, node 0 at the needle's swage);
//   3. Simulator::step() with the caller's controls plus those; the simulator calls three hooks:
//      collide (FCL broad phase, then exact narrow phase), loads (contact and friction forces with
//      their stiffness and damping, added to the implicit solve), project (hard non-penetration);
//   4. finish_step(): the force and torque fed back to each instrument, the pull on the pad.
// Contact and friction design: docs/environment.md. FCL stays inside environment.cpp (pimpl).
#include <array>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "lapknot/physics/instrument.hpp"
#include "lapknot/physics/needle.hpp"
#include "lapknot/physics/simulator.hpp"
#include "lapknot/physics/tissue.hpp"

namespace lapknot::physics {

struct InstrumentDefinition {
  std::string name = "instrument";
  InstrumentGeometry geometry;
  TrocarPose pose;                 // initial pose
};

struct NeedleStart {
  int held_by = -1;                // instrument index, -1: free
  Vec3 position = Vec3::Zero();    // centre of mass, world
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

struct PunctureDefinition {        // a stitch already made when the scene starts
  Vec3 position = Vec3::Zero();    // on the pad surface
  Vec3 normal = Vec3::UnitZ();     // outward normal of the pad face
  bool entry = true;
};

struct EnvironmentDefinition {
  std::vector<InstrumentDefinition> instruments;  // 0..2
  std::optional<PadDefinition> pad;
  std::optional<NeedleDefinition> needle;
  NeedleStart needle_start;
  std::vector<PunctureDefinition> stitch;
  double friction = 0.3;             // Coulomb, thread against instruments, pad and needle
  double friction_smoothing = 2e-3;  // m/s: below this slip speed friction fades linearly to 0
  double contact_stiffness = 2e4;    // N/m of the penalty layer (one thread radius thick)
  double puncture_friction = 0.3;    // Coulomb, thread against the puncture's ring
  double puncture_drag = 0.02;       // N, tissue grip on the thread in a puncture
  // Jaws that hold something (a node, the needle) hold a thread link pinched between their inner
  // faces too, instead of pushing it out of both at once (which squeezes it between two hard
  // layers closer than its diameter and stretches it to a tear). Part of the coupled instrument
  // model (engine::LoopOptions::couple_instruments); off by default, like it, because the bundled
  // tie scripts were tuned without it (docs/robustness.md).
  bool jaws_hold_pinched_thread = false;
  // Jaws that hold a node have no contact with the thread within a jaw radius plus the thread's
  // radius and the skin of that node along the thread (it lies in the jaws by construction; the
  // projection against one jaw there rang against the link to the held node). Part of the coupled
  // instrument model, off by default like it (docs/robustness.md, "The grip's ring"): it ended the
  // surgeon's-knot blow-up it was made for; the single throws it cost (orbits that slipped off the
  // jaws' tips) the virtual trainee now sees and winds again, and the held double's blow-up with it
  // (seed 7: the long end's stub stretched past the blow-up strain) now tears the stub instead.
  bool jaws_leave_grip_alone = false;
};

// What the environment adds to a step, and the force feedback per instrument.
struct InstrumentFeedback {
  int grasped_node = -1;
  bool holds_needle = false;
  Vec3 force = Vec3::Zero();    // N on the instrument, world frame (from the last finished step)
  Vec3 torque = Vec3::Zero();   // N m about the tip
  // N on the instrument from the thread pressing on its shaft and jaws (contact and friction, not
  // a grasp): a thread wrapped round the jaws pulls on them. World frame, last finished step.
  Vec3 contact_force = Vec3::Zero();
  // N/m: the summed penalty stiffness of those contacts (what a coupling driving the instrument
  // needs to stay implicit in them), last finished step.
  double contact_stiffness = 0;
};

struct GraspState {
  std::vector<ControlNode> controls;           // to append to the caller's controls this step
  std::array<InstrumentFeedback, 2> instruments;
};

struct Puncture {
  Vec3 position = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  // outward normal of the face it is on
  bool entry = true;
  double time = 0;              // s
  int nearest_mark = -1;
  double mark_distance_mm = 0;  // to the nearest target mark
  // The thread runs through it (the swage has followed the tip through; false again once the
  // thread's free end has slipped out).
  bool holds_thread = false;
};

struct PadStatus {
  Vec3 pull = Vec3::Zero();    // N, force the thread and needle exert on the pad (last step)
  double pull_filtered = 0;     // N, magnitude low-passed over 20 ms: what avulsion is judged on
  bool avulsed = false;
  double avulsed_at = 0;        // s
  // Gap left in the slit (m) where a stitch crosses it: slit_opening x (1 - F / slit_closing_force),
  // F the tension of the thread in the tissue times the cosine between the stitch and the slit's
  // normal; -1 when there is no slit or no stitch (two active punctures) on both sides of it.
  double slit_gap = -1;
  double slit_tension = 0;      // N, F above
};

// One contact's contribution to a free node for the implicit solve (see Simulator).
struct NodeLoad {
  int node = 0;
  Vec3 force = Vec3::Zero();
  Eigen::Matrix3d stiffness = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d damping = Eigen::Matrix3d::Zero();
};

struct EnvironmentCounters {
  long broadphase_pairs = 0;   // (thread chunk, object) pairs found by FCL in the last step
  long contacts = 0;           // link / node contacts with a load in the last sub-step
  long projected = 0;          // hard corrections made in the last sub-step
};

class Environment {
 public:
  // Throws std::invalid_argument (or lapknot::InputError for a mesh file) for a bad definition.
  Environment(EnvironmentDefinition definition, const ThreadModel& thread);
  ~Environment();
  Environment(const Environment&) = delete;
  Environment& operator=(const Environment&) = delete;

  const EnvironmentDefinition& definition() const;
  int instrument_count() const;
  const Instrument& instrument(int index) const;
  void set_instrument_pose(int index, const TrocarPose& pose);
  void set_instrument_tip_pose(int index, const Vec3& tip, const Eigen::Matrix3d& rotation, double jaw_opening);

  // Step 2 above. dt is the coming step.
  const GraspState& update(const ThreadState& thread, double dt);
  // Step 4: forces_on_controls are the simulator's control_forces() for the controls update() gave.
  void finish_step(const ThreadState& thread, std::span<const Vec3> forces_on_controls, double dt);
  // Steps 2-4 around one simulator step. caller_controls must not name nodes the environment holds.
  // When the simulator reports a failure (after its own retry), the environment is restored to
  // what it was before update(): the failed tick changed nothing in the world.
  StepReport step(Simulator& simulator, ThreadState& thread, std::span<const ControlNode> caller_controls, double dt);

  // Checkpoints of the environment's own state (everything a step changes beside the thread:
  // instrument poses, grasps, the needle, punctures and rings, the pad's status). The simulator
  // saves at the start of each step and sub-step and restores when it undoes one, so a rejected
  // sub-step or a failed step leaves the whole world as it was and can be retried; step() keeps a
  // third for the whole tick (grasps and punctures made in update() included).
  enum class Checkpoint { Step, Substep, Tick };
  void save(Checkpoint which);
  void restore(Checkpoint which);

  // Simulator hooks (called by Simulator::step when this environment is set on it).
  void collide(const ThreadState& thread, std::span<const char> is_control, double h, bool implicit);
  std::span<const NodeLoad> loads() const;
  void project(ThreadState& thread, std::span<const Vec3> start_position, std::span<const char> is_control, double h);

  const GraspState& grasp() const;
  bool has_needle() const;
  const NeedleState& needle() const;
  const NeedleShape& needle_shape() const;
  int needle_holder() const;                    // -1 when free
  std::vector<Vec3> needle_points() const;      // world, swage first, tip last
  Vec3 needle_swage() const;
  const std::vector<Puncture>& punctures() const;
  const PadStatus& pad() const;
  const EnvironmentCounters& counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lapknot::physics
