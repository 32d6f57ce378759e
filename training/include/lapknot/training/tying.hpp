#pragma once
// The virtual trainee (issue 21): both instruments driven by a closed-loop tying policy from a
// throw plan and a skill profile, through the same loop, coupling and recording as a person's
// devices.
//
// The policy is a pair of devices (hw::InstrumentDevice) and an observer. After every tick it
// reads the simulated world as a surgeon reads the monitor and feels the handles: the thread's
// nodes, what each instrument holds, the force fed back. From that it plans the next sample of
// each hand. Each phase of a throw starts from what it sees (the tail is taken where it lies, the
// wrap is made about where the jaws are) and ends on what it sees and feels: a missed tail grasp
// is retried, a throw is drawn until the felt force reaches the profile's target tension. The
// person's hand is laid over the plan: tempo, tremor, wandering, hesitations, and the errors a
// profile makes at its rates (a missed grasp, a dropped tail, a wrap in the wrong sense, a throw
// left loose, a pull hard enough to tear).
//
// Deterministic: the plan, the profile and the seed fix every draw (common/splitmix.hpp), and the
// policy sees only the loop's state, so the same scene, plan, profile and seed give the same
// samples and the same physics bits. A recording of a policy session holds those samples and
// replays like any other.
//
// The bundled tie scenes (data/scenes/instrument-tie*.json) have the left grasper over the stitch
// and the right needle driver holding the long end: the right wraps the long end round the left's
// jaws in every throw, and the left takes the tail. A throw's letter is the sense the assessment
// reads (R: the first throw's, as the classifier names it "right"; L: the other); the policy turns
// it into the sense of the right's orbit. docs/ties.md, "The virtual trainee".
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "lapknot/engine/realtime.hpp"
#include "lapknot/engine/scene.hpp"
#include "lapknot/training/session.hpp"

namespace lapknot::training {

struct PlannedThrow {
  int wraps = 1;       // 1 single, 2 double
  bool right = true;   // the sense the assessment reads: right (R) or left (L)
};

struct ThrowPlan {
  std::string text;                  // as given: "square", "2R,1L,1R"
  std::vector<PlannedThrow> throws;
  KnotType knot = KnotType::kOther;  // the classifier's name of the knot the plan ties
};

// Knot names: single (1R), square (1R,1L), granny (1R,1R), surgeon (2R,1L), fls (2R,1L,1R); or
// throws "2R,1L,1R": wraps 1-2, then R or L, 1-3 throws. field names the option in errors
// (InputError("command line", field, ...)).
ThrowPlan parse_throw_plan(const std::string& text, const std::string& field = "--tie");

// The plan that ties a knot the classifier names (overhand, square, granny, surgeon,
// fls-intracorporeal): "single", "square", ... InputError(source, "required_knot") for a knot
// the policy has no plan for (or none: an exercise that asks for no knot).
std::string plan_for_knot(std::optional<KnotType> knot, const std::string& source = "exercise");

// How a person ties: the hand over the plan, and the errors they make. Rates are per throw.
struct SkillProfile {
  std::string name = "expert";
  double tempo = 1.0;             // each move takes this many times the expert's time
  double tempo_jitter = 0.08;     // and each move, uniformly, up to this fraction more or less
  double tremor_m = 0.1e-3;       // tip tremor amplitude (m) ...
  double tremor_hz_min = 8, tremor_hz_max = 12;  // ... at a frequency in this band
  double wander_m = 0.3e-3;       // slow wandering of the path (m, about 0.3 Hz)
  double aim_m = 0.3e-3;          // where a grasp lands: uniformly within this of the aim (m)
  double hesitation_rate = 0.0;   // chance of a hesitation before each phase ...
  double hesitation_s = 0.0;      // ... of this long
  double target_tension_N = 4.0;  // what the throw is drawn to, felt through the right's force
  double overshoot = 0.1;         // and beyond it, uniformly up to this fraction, before stopping
  // Error rates, per throw.
  double missed_grasp = 0.0;      // the tail grasp lands beside the tail (seen, and retried)
  double dropped_tail = 0.0;      // the tail slips out as the left backs out (not recovered)
  double wrong_sense = 0.0;       // the wrap goes the other way (a square becomes a granny)
  double air_knot = 0.0;          // the throw is left loose: drawn to a tenth of the tension
  double tear = 0.0;              // the pull goes on until the suture tears
  double give_up_s = 0.0;         // > 0: the attempt stops after this long, unfinished (a timeout)
};

// expert, intermediate, novice (docs/ties.md), or a JSON file of those fields (any omitted take
// the expert's); InputError naming the file and field, with the allowed range, for bad content.
SkillProfile skill_profile(const std::string& name_or_path, const std::string& field = "--skill");

// What the policy did, for the report and for the validity work: the errors it made, by throw.
struct PolicyLog {
  std::vector<std::string> phases;   // "1.23 s: throw 1: wrap", in order
  int missed_grasps = 0, retried_grasps = 0, rewraps = 0;
  bool dropped_tail = false, wrong_sense = false, air_knot = false, tear_pull = false, gave_up = false;
  double peak_felt_N = 0;            // the highest force fed back to either hand
  std::string describe() const;      // "missed grasp (retried), wrong sense" or "none"
};

class TyingPolicy {
 public:
  // Throws InputError when the scene is not a tie scene (two instruments, a thread with a free
  // tail beyond the pad's marks).
  TyingPolicy(const engine::Scene& scene, ThrowPlan plan, SkillProfile skill, std::uint64_t seed);
  ~TyingPolicy();
  TyingPolicy(const TyingPolicy&) = delete;
  TyingPolicy& operator=(const TyingPolicy&) = delete;

  // The two devices (0 left, 1 right); owned by the policy, open.
  hw::InstrumentDevice* device(int instrument);
  // After every tick: reads the world and plans the next sample of each hand.
  void observe(const engine::RealtimeLoop& loop);
  // The plan is carried out (or given up): the devices report end_of_stream.
  bool done() const;
  const PolicyLog& log() const;
  const ThrowPlan& plan() const;
  const SkillProfile& skill() const;
  // The longest a session of this plan and profile may take (its moves, hesitations and retries).
  double max_duration() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// One session tied by the virtual trainee: the scene, the plan, the profile and the seed; `base`
// gives the rest (a recording path, a viewer, a test's observers).
struct TieResult {
  SessionResult session;
  PolicyLog log;
  ThrowPlan plan;
  bool as_planned = false;  // the final knot is the plan's, with no breakage and no physics fault
};
TieResult run_tie(const std::string& scene_path, const ThrowPlan& plan, const SkillProfile& skill, std::uint64_t seed,
                  SessionSpec base = {});

// The virtual trainee's planned path (issue 31), a guidance reference: each hand's tip in D, one
// sample a tick of `tick` s, as the policy carries out `plan` on the scene with a steady hand
// (steady_hand_profile: the expert's tempo without tremor, wandering, aim scatter, tempo jitter,
// hesitations or errors, so no draw of the seed moves it). Deterministic: the same build, scene
// and plan give the same path, so a recording that names it ("planned:PLAN") replays alike. It
// costs one tie session, run first. A hand the plan does not move has none (null).
SkillProfile steady_hand_profile();
std::array<std::shared_ptr<const hw::ReferencePath>, 2> planned_reference(const std::string& scene_path, const ThrowPlan& plan,
                                                                          double tick = 1e-3, SessionSpec base = {});

// A session tied by the policy: the spec's devices become the policy's, and its on_tick reads
// the world for it (a test's own on_tick still runs after). The policy must outlive the session.
void attach_policy(SessionSpec& spec, TyingPolicy& policy);

}  // namespace lapknot::training
