#include "lapknot/training/tying.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <functional>
#include <optional>

#include "lapknot/topology/knot_classify.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/common/splitmix.hpp"
#include "lapknot/engine/json_reader.hpp"

namespace lapknot::training {

using Vec3 = Eigen::Vector3d;

// ------------------------------------------------------------------------------------ the plan

ThrowPlan parse_throw_plan(const std::string& text, const std::string& field) {
  struct Named {
    const char* name;
    const char* throws;
    KnotType knot;
  };
  static const Named kNamed[] = {{"single", "1R", KnotType::kOverhand},  {"square", "1R,1L", KnotType::kSquare},
                                 {"granny", "1R,1R", KnotType::kGranny}, {"surgeon", "2R,1L", KnotType::kSurgeon},
                                 {"fls", "2R,1L,1R", KnotType::kFlsIntracorporeal}};
  ThrowPlan plan;
  plan.text = text;
  std::string throws = text;
  bool named = false;
  for (const Named& n : kNamed) {
    if (text == n.name) throws = n.throws, plan.knot = n.knot, named = true;
  }
  const std::string allowed =
      "a knot (single, square, granny, surgeon, fls) or 1-3 throws such as 2R,1L,1R (wraps 1 or 2, then R or L)";
  std::size_t at = 0;
  while (at <= throws.size()) {
    const std::size_t comma = std::min(throws.find(',', at), throws.size());
    const std::string one = throws.substr(at, comma - at);
    if (one.size() != 2 || (one[0] != '1' && one[0] != '2') || (one[1] != 'R' && one[1] != 'L')) {
      throw InputError("command line", field, "'" + text + "' is not a throw plan: give " + allowed);
    }
    plan.throws.push_back({one[0] - '0', one[1] == 'R'});
    at = comma + 1;
  }
  if (plan.throws.size() > 3) throw InputError("command line", field, "'" + text + "' has more than 3 throws: give " + allowed);
  if (!named) {
    // The knot the throws make (docs/knots.md): what the classifier will call it.
    const auto& t = plan.throws;
    const bool alternate1 = t.size() > 1 && t[1].right != t[0].right;
    if (t.size() == 1) plan.knot = t[0].wraps == 1 ? KnotType::kOverhand : KnotType::kDoubleOverhand;
    else if (t.size() == 2 && t[1].wraps == 1)
      plan.knot = t[0].wraps == 1 ? (alternate1 ? KnotType::kSquare : KnotType::kGranny) : (alternate1 ? KnotType::kSurgeon : KnotType::kSurgeonGranny);
    else if (t.size() == 3 && t[0].wraps == 2 && t[1].wraps == 1 && t[2].wraps == 1 && alternate1 && t[2].right != t[1].right) plan.knot = KnotType::kFlsIntracorporeal;
    else plan.knot = KnotType::kOther;
  }
  return plan;
}

std::string plan_for_knot(std::optional<KnotType> knot, const std::string& source) {
  if (knot == KnotType::kOverhand) return "single";
  if (knot == KnotType::kSquare || knot == KnotType::kGranny || knot == KnotType::kSurgeon) return std::string(to_string(*knot));
  if (knot == KnotType::kFlsIntracorporeal) return "fls";
  throw InputError(source, "required_knot",
                   std::string("the virtual trainee ties overhand, square, granny, surgeon or fls-intracorporeal; this exercise asks for ") +
                       (knot ? "'" + std::string(to_string(*knot)) + "'" : std::string("no knot")));
}

// ------------------------------------------------------------------------------------ skill

namespace {

SkillProfile expert_profile() { return SkillProfile{}; }

SkillProfile intermediate_profile() {
  SkillProfile s;
  s.name = "intermediate";
  s.tempo = 1.25;
  s.tempo_jitter = 0.15;
  s.tremor_m = 0.2e-3;
  s.wander_m = 0.8e-3;
  s.aim_m = 0.6e-3;
  s.hesitation_rate = 0.15;
  s.hesitation_s = 0.6;
  s.target_tension_N = 5.0;
  s.overshoot = 0.3;
  s.missed_grasp = 0.1;
  s.dropped_tail = 0.03;
  s.wrong_sense = 0.05;
  s.air_knot = 0.05;
  return s;
}

SkillProfile novice_profile() {
  SkillProfile s;
  s.name = "novice";
  s.tempo = 1.6;
  s.tempo_jitter = 0.25;
  s.tremor_m = 0.35e-3;
  s.wander_m = 1.5e-3;
  s.aim_m = 1.0e-3;
  s.hesitation_rate = 0.35;
  s.hesitation_s = 1.2;
  s.target_tension_N = 6.0;
  s.overshoot = 0.8;
  s.missed_grasp = 0.25;
  s.dropped_tail = 0.1;
  s.wrong_sense = 0.2;
  s.air_knot = 0.15;
  s.tear = 0.08;
  return s;
}

}  // namespace

SkillProfile skill_profile(const std::string& name_or_path, const std::string& field) {
  if (name_or_path == "expert") return expert_profile();
  if (name_or_path == "intermediate") return intermediate_profile();
  if (name_or_path == "novice") return novice_profile();
  if (name_or_path.find(".json") == std::string::npos) {
    throw InputError("command line", field, "'" + name_or_path + "' is not a profile: give expert, intermediate, novice or a JSON file");
  }
  const nlohmann::json document = engine::Reader::parse_file(name_or_path);
  const engine::Reader r(document, name_or_path);
  r.expect_object({"name", "base", "tempo", "tempo_jitter", "tremor_mm", "tremor_hz", "wander_mm", "aim_mm",
                   "hesitation_rate", "hesitation_s", "target_tension_N", "overshoot", "missed_grasp", "dropped_tail",
                   "wrong_sense", "air_knot", "tear", "give_up_s"});
  SkillProfile s = expert_profile();
  if (r.has("base")) {
    const std::string base = r.at("base").one_of({"expert", "intermediate", "novice"});
    s = skill_profile(base, field);
  }
  s.name = r.has("name") ? r.at("name").string() : name_or_path;
  s.tempo = r.number_or("tempo", s.tempo, 0.5, 4.0);
  s.tempo_jitter = r.number_or("tempo_jitter", s.tempo_jitter, 0.0, 0.5);
  s.tremor_m = 1e-3 * r.number_or("tremor_mm", s.tremor_m * 1e3, 0.0, 2.0);
  if (r.has("tremor_hz")) {
    const engine::Reader band = r.at("tremor_hz");
    band.expect_array();
    if (band.size() != 2) band.fail("must be [low, high] in Hz");
    s.tremor_hz_min = band.at(std::size_t{0}).number_in(1.0, 30.0);
    s.tremor_hz_max = band.at(std::size_t{1}).number_in(s.tremor_hz_min, 30.0);
  }
  s.wander_m = 1e-3 * r.number_or("wander_mm", s.wander_m * 1e3, 0.0, 5.0);
  s.aim_m = 1e-3 * r.number_or("aim_mm", s.aim_m * 1e3, 0.0, 3.0);
  s.hesitation_rate = r.number_or("hesitation_rate", s.hesitation_rate, 0.0, 1.0);
  s.hesitation_s = r.number_or("hesitation_s", s.hesitation_s, 0.0, 10.0);
  s.target_tension_N = r.number_or("target_tension_N", s.target_tension_N, 0.5, 30.0);
  s.overshoot = r.number_or("overshoot", s.overshoot, 0.0, 3.0);
  s.missed_grasp = r.number_or("missed_grasp", s.missed_grasp, 0.0, 1.0);
  s.dropped_tail = r.number_or("dropped_tail", s.dropped_tail, 0.0, 1.0);
  s.wrong_sense = r.number_or("wrong_sense", s.wrong_sense, 0.0, 1.0);
  s.air_knot = r.number_or("air_knot", s.air_knot, 0.0, 1.0);
  s.tear = r.number_or("tear", s.tear, 0.0, 1.0);
  s.give_up_s = r.number_or("give_up_s", s.give_up_s, 0.0, 600.0);
  return s;
}

std::string PolicyLog::describe() const {
  std::string out;
  auto add = [&](bool on, const std::string& what) {
    if (on) out += (out.empty() ? "" : ", ") + what;
  };
  add(missed_grasps > 0, std::to_string(missed_grasps) + " missed grasp" + (missed_grasps > 1 ? "s" : ""));
  add(retried_grasps > 0, std::to_string(retried_grasps) + " grasp" + (retried_grasps > 1 ? "s" : "") + " retried");
  add(rewraps > 0, std::to_string(rewraps) + " wrap" + (rewraps > 1 ? "s" : "") + " redone");
  add(wrong_sense, "a wrap in the wrong sense");
  add(dropped_tail, "a dropped tail");
  add(air_knot, "a throw left loose");
  add(tear_pull, "a pull to tearing");
  add(gave_up, "gave up");
  return out.empty() ? "none" : out;
}

// ------------------------------------------------------------------------------------ the policy

// Not anonymous: TyingPolicy::Impl, which has external linkage, holds these.
namespace policy_detail {

// The first throw's C-loop on the bundled tie scenes (tools/make_ties.py, plan_tie, whose values
// these are): the short scene's, and the long-end scene's, whose longer tail the search of
// docs/ties.md re-tuned.
struct CLoop {
  double orbit = 0.012, wrap_along = 0.013, slack = 0.4, open = 0.35, take_along = 0.0075, hold_tight = 0.2;
  int stub = 5;
  Vec3 pull_left{-0.0105, -0.004, 0.008}, pull_right{0.022, 0.004, 0.008};
};
CLoop short_tail_cloop() { return {}; }
CLoop long_tail_cloop() {
  CLoop c;
  c.orbit = 0.0092, c.wrap_along = 0.0113, c.slack = 0.2, c.open = 0.48, c.take_along = 0.006, c.hold_tight = 0.235;
  c.stub = 2;
  c.pull_left = {-0.019, -0.004, 0.0076}, c.pull_right = {0.062, 0.004, 0.008};
  return c;
}

// The double first throw (make_ties.py, plan_double_first_throw, DOUBLE_FIRST["surgeon"]).
struct DoubleFirst {
  double pre_back = 0.0034280885419379647, pre_up = 0.0008148290582144052, wrap_at = 0.0014910109047410463;
  double orbit = 0.008510497654154023, over_deg = 260.7653691588565, slack = 0.2629191429509434;
  double open = 0.4572508649139298, take_along = 0.007012665332658093, hold_tight = 0.21683824142486494;
  double feed = 0.2860532733815829, pull_left_x = -0.023533045401449317, pull_right_x = 0.0512283713037422;
  int stub = 2;
};

// A later throw (make_ties.py, SECOND_THROW): the tail let go, the left's jaws up over the knot,
// the right's orbit round them, the tail taken where it lies, drawn through and laid down.
struct LaterThrow {
  double ease, wrap_along, orbit, over_deg, slack, open;
  int take;  // nodes from the tail's end (make_ties.py counts from the start: 165 nodes)
  double take_dz, approach_dz, feed, back;
  Vec3 wrap_off, pull_left, pull_right;
};
// After a single first throw, alternating (a square) and not (a granny); after a double,
// alternating (the surgeon's); and the FLS knot's third.
const LaterThrow kSquareSecond{0.07852, 0.00608, 0.00827, 200, 0.21575, 0.47609, 2, 0.00009, 0.0052, 0.38987, 0.01461,
                               {-0.00822, -0.00476, 0.02275}, {-0.01614, -0.00769, 0.01241}, {0.04573, -0.0002, 0.00732}};
const LaterThrow kGrannySecond{0.06698, 0.01158, 0.00908, 47.46, 0.12905, 0.48884, 7, 0.00045, 0.00684, 0.38876, 0.00895,
                               {-0.01029, 0.00243, 0.02582}, {-0.01697, -0.0037, 0.0086}, {0.05769, 0.00484, 0.0072}};
const LaterThrow kSurgeonSecond{0.2826510500495375, 0.010512572126683578, 0.011559145098637476, 219.05447376885607,
                                0.2953540778233697, 0.4343338972768761, 2, 0.0005263428463458631,
                                0.00021472502291943529, 0.10853307780710447, 0.008566230674764037,
                                {0.0018830953230400023, 0.001603023828827127, 0.022215205343862968},
                                {-0.019843371695788703, -0.0031391532809107066, 0.01599320985419597},
                                {0.05287922022887889, 0.0035619223149437884, 0.007093081424901338}};
const LaterThrow kFlsThird{0.1175921522092553, 0.007258071123643608, 0.012058769889686112, 138.19816455709233,
                           0.2030285934822251, 0.5227652791700049, 4, 0.0003792892959843802, 0.0028113124037571864,
                           0.07327006651312619, 0.013891083380674324,
                           {-0.00721057306992067, -0.0061228844555719876, 0.024445665657858346},
                           {-0.015208490687345703, 0.0005881136007273779, 0.013180667945209829},
                           {0.042615597945915164, 0.0003900358036265112, 0.009001306259067485}};

constexpr double kHoldRight = 0.29;   // the right's jaws on the long end
constexpr double kHold = 0.25;        // the left's jaws on the tail
constexpr double kDropped = 0.6;      // jaws that let the tail slip (above release_above, 0.3)
constexpr double kReleaseBack = 0.012, kReleaseLift = 0.005, kReleaseDwell = 0.5, kTakeBackOff = 0.006;
constexpr int kMaxGraspRetries = 2;
// How much nearer the left's hinge each C-loop wrap made again is (m; look_at_cloop): on the long-end
// scene, seed 6, an orbit at the first wrap's place slipped off the tips again twice, and one 8 mm
// nearer caught.
constexpr double kRewrapTowardHinge = 0.008;
// The held later throw (later_held): the wrap's centre on the left's shaft, behind the hinge (m);
// the furthest the left draws back; how far into the shaft a loop still counts as on the
// instrument; the force the right lets through as it gives way (N).
constexpr double kHeldWrapAlong = -0.005, kHeldDraw = 0.05, kShaftInside = 0.08, kGiveWay = 0.3;
// The held double first throw (first_double_held), each measured on 12 expert seeds of the
// long-end scene (docs/ties.md): the wrap 2 mm behind the hinge (5 mm: 4 tied; on the hinge or
// the jaws, the orbit caught the tail's stub: 1 and 0 tied, 8 and 9 torn); the orbit 120 degrees
// past its two turns; the right coming 35% of the way in for the slack (20%: 6 tied); the draw up
// to 80 mm.
constexpr double kHeldDoubleAlong = -0.002, kHeldDoubleOverDeg = 120, kHeldDoubleSlack = 0.35, kHeldDoubleDraw = 0.08;
// A hand stops a move where the links beside its grasp pass this fraction of the breaking load (0.5: 15.5 N for 3-0 nylon). Without it, 1 of 8 expert square knots tore its
// tail's stub as the second loop slid off the jaws over it; with it, none.
constexpr double kGuard = 0.5;
// A hand that gives way (a yield move) moves along the force it feels at this speed per newton past
// its allowance, and no faster.
constexpr double kYieldGain = 0.02, kYieldSpeed = 0.04;  // m/s per N, m/s
// A hand that gives way does not bring its shaft closer than this to the other's (the simulated
// instruments pass through each other; a person's do not): the right giving way to the held
// draw's pull came within 0.6 mm of the left's shaft and the tail tore between them (docs/ties.md,
// "The hand that eases").
constexpr double kShaftGap = 0.005;
// Before a held later throw the left eases the tail until the links beside its grasp pull less
// than this: after the held double's lay-down the tail was left at 20 N (65% of the breaking load)
// through the whole second throw.
constexpr double kEaseBelow = 3.0;
constexpr double kRollRate = 6.0;     // rad/s, the fastest the jaws are turned
constexpr double kTick = 1e-3;        // s, the loop's tick (the policy plans one sample a tick)

double min_jerk(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10 + tau * (-15 + 6 * tau));
}

// One move of one hand: its grip point (the jaws' middle) along a path in a time, min-jerk.
struct Move {
  enum class Kind { line, arc, jaws, hold, yield } kind = Kind::hold;
  double duration = 0;
  Vec3 to = Vec3::Zero();                      // line
  std::function<Vec3()> live;                  // line: the target read again every tick
  Vec3 centre = Vec3::Zero(), e1 = Vec3::UnitX(), e2 = Vec3::UnitY();  // arc
  double radius = 0, phi0 = 0, phi1 = 0;
  double jaw_to = 0;                           // jaws
  double stop_force = 0;                       // > 0: the move stops when the felt force passes it
  double stop_drag = 0;                        // > 0: ... or the thread's tension in the jaws
  std::function<bool()> until;                 // set: the move also stops once this holds
  double allow_N = 0;                          // yield: the force let through before giving way
  // Set when the move starts.
  bool started = false;
  double t0 = 0;
  Vec3 from = Vec3::Zero();
  double jaw_from = 0;
};

struct Hand {
  int index = 0;
  Vec3 pivot = Vec3::Zero();
  double grip_along = 0.0075;
  Vec3 grip = Vec3::Zero();     // the plan's grip point, before the person's hand
  double jaw = 0, roll = 0;
  std::optional<Vec3> face;     // the jaws' width axis is turned towards this point
  std::deque<Move> moves;
  // The person's hand.
  double tremor_hz = 10;
  std::array<double, 3> tremor_phase{}, wander_phase{};
  hw::DeviceSample sample;

  Vec3 axis_at(const Vec3& p) const { return (p - pivot).normalized(); }
  bool idle() const { return moves.empty(); }
};

// The roll that turns a hand's jaws' width axis towards `towards` (physics convention, see
// physics/instrument.hpp): a thread held at the grip and pulled that way leaves across the jaws.
double roll_facing(const Hand& h, const Vec3& grip, const Vec3& towards) {
  const Vec3 d = h.axis_at(grip);
  const Vec3 e1 = physics::roll_reference(d);
  const Vec3 e2 = d.cross(e1);
  Vec3 r = towards - grip;
  r = r - d * r.dot(d);
  if (r.norm() < 1e-9) return h.roll;
  r.normalize();
  const Vec3 u = r.cross(d);
  return std::atan2(u.dot(e2), u.dot(e1));
}

class PolicyDevice final : public hw::InstrumentDevice {
 public:
  PolicyDevice(TyingPolicy::Impl& impl, int index) : impl_(impl), index_(index) {}
  void open() override {}
  hw::ReadStatus read(double t_now_s, hw::DeviceSample& sample) override;
  void write(const hw::ForceCommand& command) override { last_ = command; }
  std::string_view kind() const override { return "policy"; }
  const hw::DeviceLimits& limits() const override { return limits_; }
  void close() override {}

 private:
  TyingPolicy::Impl& impl_;
  int index_;
  hw::DeviceLimits limits_;
  hw::ForceCommand last_;
};

}  // namespace policy_detail

using namespace policy_detail;

struct TyingPolicy::Impl {
  ThrowPlan plan;
  SkillProfile skill;
  SplitMix64 rng;
  PolicyLog log;
  std::array<Hand, 2> hands;
  std::array<std::unique_ptr<PolicyDevice>, 2> devices;
  int nodes = 0;
  int hole_node = 0;                // the tail's hole in the pad: the tail is the thread beyond it
  Vec3 origin = Vec3::Zero();       // between the pad's marks: where the knot is laid down
  Vec3 hole_long = Vec3(-0.005, 0, 0);
  CLoop cloop;
  DoubleFirst double_first;
  bool long_tail = false;           // a tail over 27 mm (the long-end scene's 32 mm)
  bool finished = false;
  double guard_N = 1e9;             // see line(): a fraction of the thread's breaking load

  // What the policy sees, from the last tick.
  double now = 0;
  std::vector<Vec3> thread;
  std::array<int, 2> held{-1, -1};
  std::array<double, 2> felt{0, 0};  // N, the force fed back, low-passed over about 10 ms
  std::array<Vec3, 2> felt_vector{Vec3::Zero(), Vec3::Zero()};  // N, the same force as a vector
  std::array<double, 2> drag{0, 0};  // N, the highest tension of the links beside the held node
  bool torn = false;

  struct Phase {
    std::string name;
    std::function<void()> begin;
  };
  std::deque<Phase> phases;

  Impl(const engine::Scene& scene, ThrowPlan p, SkillProfile s, std::uint64_t seed)
      : plan(std::move(p)), skill(std::move(s)), rng(scrambled_seed(seed)) {
    if (!scene.environment || scene.environment->instruments.size() < 2) {
      throw InputError(scene.source, "environment.instruments",
                       "a tie by --tie needs a scene with two instruments (a grasper and a needle driver), as "
                       "data/scenes/instrument-tie.json");
    }
    nodes = scene.model.node_count;
    if (scene.environment->pad && scene.environment->pad->marks.size() >= 2) {
      const auto& marks = scene.environment->pad->marks;
      origin = 0.5 * (marks[0] + marks[1]);
      hole_long = marks[0];
    }
    thread = scene.initial.position;
    for (int i = 0; i < 2; ++i) {
      const physics::InstrumentDefinition& def = scene.environment->instruments[static_cast<std::size_t>(i)];
      Hand& h = hands[static_cast<std::size_t>(i)];
      h.index = i;
      h.pivot = def.pose.pivot;
      h.grip_along = 0.5 * def.geometry.jaw_length;
      const Vec3 d = def.pose.direction.normalized();
      h.grip = def.pose.pivot + (def.pose.depth + h.grip_along) * d;
      h.jaw = def.pose.jaw_opening;
      h.roll = def.pose.roll;
      h.tremor_hz = rng.uniform(skill.tremor_hz_min, skill.tremor_hz_max);
      for (double& phase : h.tremor_phase) phase = rng.uniform(0.0, 2 * M_PI);
      for (double& phase : h.wander_phase) phase = rng.uniform(0.0, 2 * M_PI);
      h.sample = sample_of(h, 0.0);
      devices[static_cast<std::size_t>(i)] = std::make_unique<PolicyDevice>(*this, i);
    }
    // The tail: the thread beyond the node nearest the short tail's hole (the second mark).
    const Vec3 hole_short = scene.environment->pad && scene.environment->pad->marks.size() >= 2
                                ? scene.environment->pad->marks[1] : Vec3(0.005, 0, 0);
    for (int n = 0; n < nodes; ++n) {
      if ((thread[n] - hole_short).norm() < (thread[hole_node] - hole_short).norm()) hole_node = n;
    }
    double tail = 0;
    for (int n = hole_node; n + 1 < nodes; ++n) tail += (thread[n + 1] - thread[n]).norm();
    if (tail < 0.015) {
      throw InputError(scene.source, "shape", "a tie by --tie needs a free tail of at least 15 mm beyond the pad's second mark; this one has " +
                                                  std::to_string(tail * 1e3) + " mm");
    }
    long_tail = tail > 0.027;
    cloop = long_tail ? long_tail_cloop() : short_tail_cloop();
    guard_N = kGuard * scene.model.breaking_load;
    plan_throws();
  }

  // ---------------------------------------------------------------- the person's hand
  hw::DeviceSample sample_of(const Hand& h, double t) const {
    Vec3 grip = h.grip;
    if (skill.tremor_m > 0) {
      const double a = skill.tremor_m / std::sqrt(3.0), w = 2 * M_PI * h.tremor_hz * t;
      grip += a * Vec3(std::sin(w + h.tremor_phase[0]), std::sin(w + h.tremor_phase[1]), std::sin(w + h.tremor_phase[2]));
    }
    if (skill.wander_m > 0) {
      const double a = skill.wander_m / std::sqrt(3.0), w = 2 * M_PI * 0.3 * t;
      grip += a * Vec3(std::sin(w + h.wander_phase[0]), std::sin(0.83 * w + h.wander_phase[1]),
                       std::sin(1.21 * w + h.wander_phase[2]));
    }
    const Vec3 offset = grip - h.pivot;
    const double n = offset.norm();
    hw::DeviceSample s;
    s.timestamp_s = t;
    s.direction_D = offset / n;  // the scene's trocars are unrotated: D differs from the world by the pivot
    s.insertion_depth_m = n - h.grip_along;
    s.roll_rad = h.roll;
    s.jaw_opening = std::clamp(h.jaw, 0.0, 1.0);
    return s;
  }

  double tempo() { return skill.tempo * (1 + skill.tempo_jitter * rng.uniform(-1.0, 1.0)); }

  // ---------------------------------------------------------------- moves
  void line(int i, const Vec3& to, double duration, double stop_force = 0) {
    Move m;
    m.kind = Move::Kind::line;
    m.to = to;
    m.duration = duration * tempo();
    m.stop_force = stop_force;
    // A hand stops where the thread pulls back hard at its grasp: an expert's feel for a suture
    // near its breaking load (a tearing pull goes on regardless).
    m.stop_drag = stop_force >= 1e3 ? 0 : guard_N;
    hands[static_cast<std::size_t>(i)].moves.push_back(std::move(m));
  }
  void live_line(int i, std::function<Vec3()> target, double duration) {
    Move m;
    m.kind = Move::Kind::line;
    m.live = std::move(target);
    m.duration = duration * tempo();
    hands[static_cast<std::size_t>(i)].moves.push_back(std::move(m));
  }
  void arc(int i, const Vec3& centre, const Vec3& e1, const Vec3& e2, double radius, double phi0, double phi1, double duration) {
    Move m;
    m.kind = Move::Kind::arc;
    m.centre = centre, m.e1 = e1, m.e2 = e2, m.radius = radius, m.phi0 = phi0, m.phi1 = phi1;
    m.duration = duration * tempo();
    hands[static_cast<std::size_t>(i)].moves.push_back(std::move(m));
  }
  void jaws(int i, double opening, double duration) {
    Move m;
    m.kind = Move::Kind::jaws;
    m.jaw_to = opening;
    m.duration = duration * tempo();
    hands[static_cast<std::size_t>(i)].moves.push_back(std::move(m));
  }
  // The hand gives way to the thread's pull (moves along the force it feels) until `until` holds.
  void give_way(int i, double allow_N, std::function<bool()> until) {
    Move m;
    m.kind = Move::Kind::yield;
    m.duration = 30;  // s: a bound; `until` ends it
    m.allow_N = allow_N;
    m.until = std::move(until);
    hands[static_cast<std::size_t>(i)].moves.push_back(std::move(m));
  }
  void hold(int i, double duration) {
    Move m;
    m.kind = Move::Kind::hold;
    m.duration = duration;
    hands[static_cast<std::size_t>(i)].moves.push_back(std::move(m));
  }
  // Where the hand's grip will be once its queued moves are done (for planning in one phase).
  Vec3 grip_after(int i) const {
    const Hand& h = hands[static_cast<std::size_t>(i)];
    Vec3 g = h.grip;
    for (const Move& m : h.moves) {
      if (m.kind == Move::Kind::line) g = m.live ? m.live() : m.to;
      if (m.kind == Move::Kind::arc) g = m.centre + m.radius * (std::cos(m.phi1) * m.e1 + std::sin(m.phi1) * m.e2);
    }
    return g;
  }

  // The least distance between hand h's shaft (pivot to jaw tips) with its grip at `grip`, and the
  // other hand's shaft where it is now.
  static double shaft_gap(const Hand& h, const Vec3& grip, const Hand& other) {
    const Vec3 a0 = h.pivot, a1 = grip + h.grip_along * h.axis_at(grip);
    const Vec3 b0 = other.pivot, b1 = other.grip + other.grip_along * other.axis_at(other.grip);
    const Vec3 u = a1 - a0, v = b1 - b0, w = a0 - b0;
    const double a = u.dot(u), b = u.dot(v), c = v.dot(v), d = u.dot(w), e = v.dot(w);
    const double den = a * c - b * b;
    double s = den > 1e-18 ? std::clamp((b * e - c * d) / den, 0.0, 1.0) : 0.0;
    double t = std::clamp((b * s + e) / c, 0.0, 1.0);
    s = std::clamp((b * t - d) / a, 0.0, 1.0);
    return (w + s * u - t * v).norm();
  }

  // Advances hand h to time t (the next tick's read). Returns nothing; pops finished moves.
  void advance(Hand& h, double t) {
    while (!h.moves.empty()) {
      Move& m = h.moves.front();
      if (!m.started) {
        m.started = true;
        m.t0 = t;
        m.from = h.grip;
        m.jaw_from = h.jaw;
      }
      const double tau = m.duration > 0 ? (t - m.t0) / m.duration : 1.0;
      const double s = min_jerk(tau);
      switch (m.kind) {
        case Move::Kind::line: {
          const Vec3 to = m.live ? m.live() : m.to;
          h.grip = m.from + s * (to - m.from);
          break;
        }
        case Move::Kind::arc: {
          const double phi = m.phi0 + s * (m.phi1 - m.phi0);
          h.grip = m.centre + m.radius * (std::cos(phi) * m.e1 + std::sin(phi) * m.e2);
          break;
        }
        case Move::Kind::jaws: h.jaw = m.jaw_from + s * (m.jaw_to - m.jaw_from); break;
        case Move::Kind::yield: {
          const Vec3& f = felt_vector[static_cast<std::size_t>(h.index)];
          const double excess = f.norm() - m.allow_N;
          if (excess > 0) {
            const Vec3 next = h.grip + std::min(kYieldGain * excess, kYieldSpeed) * kTick * f.normalized();
            const Hand& other = hands[static_cast<std::size_t>(1 - h.index)];
            const double before = shaft_gap(h, h.grip, other), after = shaft_gap(h, next, other);
            if (!(after < kShaftGap && after < before)) h.grip = next;
          }
          break;
        }
        case Move::Kind::hold: break;
      }
      const std::size_t i = static_cast<std::size_t>(h.index);
      // Its own grasp's drag: stopped on the other's too, the single throw tied less often (12 of
      // 16 long-end seeds, against 15).
      // The drag stops a move that pulls against the thread, not one that goes with its pull and
      // eases it: stopped there, the left held the tail at 20 N after the held double's lay-down,
      // its move towards the knot refused (docs/ties.md, "The hand that eases").
      const bool relaxing = m.kind == Move::Kind::line && ((m.live ? m.live() : m.to) - h.grip).dot(felt_vector[i]) > 0;
      const bool stopped = (m.stop_force > 0 && felt[i] >= m.stop_force) || (m.stop_drag > 0 && drag[i] >= m.stop_drag && !relaxing) ||
                           (m.until && m.until());
      if (tau < 1.0 && !stopped) break;
      h.moves.pop_front();
    }
    if (h.face) {
      // w and -w alike: the least turn, at a wrist's pace (the device guard takes a faster roll
      // for a jump).
      const double target = roll_facing(h, h.grip, *h.face);
      const double turn = std::remainder(target - h.roll, M_PI);
      h.roll += std::clamp(turn, -kRollRate * kTick, kRollRate * kTick);
    }
  }

  // ---------------------------------------------------------------- phases
  void phase(std::string name, std::function<void()> begin) { phases.push_back({std::move(name), std::move(begin)}); }
  // A phase that comes before every one queued (a check of what was just done, a retry).
  void phase_next(std::string name, std::function<void()> begin) { phases.push_front({std::move(name), std::move(begin)}); }
  void note(const std::string& what) {
    char t[32];
    std::snprintf(t, sizeof t, "%.2f s: ", now);
    log.phases.push_back(t + what);
  }

  // How far the thread winds round the left's jaws (rad, signed as the orbit's sense): the angle
  // swept about their axis by the thread's nodes that lie along them and near them.
  double wrap_angle() const {
    const Hand& left = hands[0];
    const Vec3 d = left.axis_at(left.grip);
    const Vec3 hinge = left.grip - d * left.grip_along;
    const Vec3 up = (Vec3::UnitZ() - d * d.z()).normalized();
    const Vec3 e2 = d.cross(up);
    double total = 0, previous = 0;
    bool have = false;
    for (int n = 0; n < nodes; ++n) {
      const Vec3 r = thread[static_cast<std::size_t>(n)] - hinge;
      const double along = r.dot(d);
      const Vec3 across = r - along * d;
      const bool near = along > -2e-3 && along < 2 * left.grip_along + 2e-3 && across.norm() < 6e-3;
      if (!near) {
        have = false;
        continue;
      }
      const double phi = std::atan2(across.dot(e2), across.dot(up));
      if (have) total += std::remainder(phi - previous, 2 * M_PI);
      previous = phi, have = true;
    }
    return total;
  }

  // How many times the long end winds round the left instrument (signed as the orbit's sense): the
  // signed crossings of the instrument's axis, from `behind` m behind the hinge to the jaws' ends,
  // with the loop the long end makes from the right's grasp to the tail's hole, closed by a straight
  // line and fanned from its centroid. A wrap round the jaws counts 1 (2 for a double); a loop that
  // has slid off the jaws' ends counts 0. (The angle the nodes sweep about the axis, wrap_angle(),
  // counts the right's own place on its orbit too: 1.0-1.2 turns with nothing round the jaws.)
  int loop_piercings(double behind) const {
    const Hand& left = hands[0];
    const Vec3 d = left.axis_at(left.grip);
    const Vec3 hinge = left.grip - d * left.grip_along;
    const Vec3 q0 = hinge - behind * d, q1 = hinge + 2 * left.grip_along * d;
    const int from = std::max(0, held[1]), to = hole_node;
    if (to - from < 3) return 0;
    Vec3 c = Vec3::Zero();
    for (int n = from; n <= to; ++n) c += thread[static_cast<std::size_t>(n)];
    c /= (to - from + 1);
    const Vec3 dir = q1 - q0;
    int count = 0;
    for (int n = from; n <= to; ++n) {
      // The segment q0 + s dir, s in [0, 1], against the triangle (c, a, b) (Moller-Trumbore).
      const Vec3 e1 = thread[static_cast<std::size_t>(n)] - c;
      const Vec3 e2 = thread[static_cast<std::size_t>(n == to ? from : n + 1)] - c;
      const Vec3 p = dir.cross(e2);
      const double det = e1.dot(p);
      if (std::abs(det) < 1e-18) continue;
      const Vec3 s0 = q0 - c;
      const double u = s0.dot(p) / det;
      const Vec3 qv = s0.cross(e1);
      const double v = dir.dot(qv) / det, s = e2.dot(qv) / det;
      if (u < 0 || v < 0 || u + v > 1 || s < 0 || s > 1) continue;
      count += det > 0 ? 1 : -1;
    }
    return count;
  }

  // The knot the plan's first k + 1 throws make, and the knot the thread makes now.
  KnotType knot_after(int k) const {
    ThrowPlan prefix;
    prefix.throws.assign(plan.throws.begin(), plan.throws.begin() + k + 1);
    std::string text;
    for (const PlannedThrow& t : prefix.throws) text += std::string(text.empty() ? "" : ",") + char('0' + t.wraps) + (t.right ? 'R' : 'L');
    return parse_throw_plan(text, "plan").knot;
  }
  KnotType knot_now() const { return topology::classify_knot(thread).type; }

  // A tail node, counted from the tail's end (0 is the end).
  Vec3 tail_node(int from_end) const { return thread[static_cast<std::size_t>(nodes - 1 - from_end)]; }

  // The right circles the left's axis about the point `along` from the left's hinge, starting on
  // its own side, `turn` rad (positive anticlockwise seen from behind the left). Returns the centre.
  Vec3 circle_left_jaws(double along, double radius, double turn, double approach_s, double orbit_s) {
    Hand& left = hands[0];
    const Vec3 grip = grip_after(0);
    const Vec3 d = left.axis_at(grip);
    const Vec3 centre = grip - d * left.grip_along + d * along;
    const Vec3 up = (Vec3::UnitZ() - d * d.z()).normalized();
    const Vec3 e2 = d.cross(up);
    Vec3 start = grip_after(1) - centre;
    start = (start - d * start.dot(d)).normalized();
    const double phi = std::atan2(start.dot(e2), start.dot(up));
    hands[1].face = centre;
    line(1, centre + radius * (std::cos(phi) * up + std::sin(phi) * e2), approach_s);
    arc(1, centre, up, e2, radius, phi, phi + turn, orbit_s);
    return centre;
  }

  // The orbit's sense for a planned throw, and the wrong-sense error.
  double orbit_sense(const PlannedThrow& t, int k) {
    double sense = t.right ? +1.0 : -1.0;
    if (rng.chance(skill.wrong_sense)) {
      sense = -sense;
      log.wrong_sense = true;
      note("throw " + std::to_string(k + 1) + ": wraps the wrong way");
    }
    return sense;
  }

  // The left takes the tail: comes onto it where it lies now (the aim read every tick), closes,
  // and looks: holding a tail node, the throw goes on; else it opens, backs off and comes again.
  void take_tail(int from_end, double take_along, double approach_back, double approach_up, double approach_s,
                 int k, bool first_try = true) {
    Hand& left = hands[0];
    Vec3 miss = Vec3::Zero();
    if (first_try && rng.chance(skill.missed_grasp)) {
      // Beside the tail by 4 mm, across the jaws' axis: the jaws close on nothing.
      const Vec3 d = left.axis_at(tail_node(from_end));
      miss = 4e-3 * d.cross(Vec3::UnitZ()).normalized();
      ++log.missed_grasps;
      note("throw " + std::to_string(k + 1) + ": the tail grasp goes beside it");
    }
    const double aim = skill.aim_m;
    const Vec3 scatter = aim * Vec3(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)) / std::sqrt(3.0);
    auto grip_at = [this, from_end, take_along, miss, scatter] {
      const Vec3 node = tail_node(from_end);
      const Vec3 d = hands[0].axis_at(node);
      return Vec3(node - d * (take_along - hands[0].grip_along) + miss + scatter);
    };
    auto approach = [this, grip_at, approach_back, approach_up] {
      const Vec3 g = grip_at();
      return Vec3(g - hands[0].axis_at(g) * approach_back + Vec3(0, 0, approach_up));
    };
    live_line(0, approach, approach_s);
    live_line(0, grip_at, 0.3);
    jaws(0, kHold, 0.2);
    hold(0, 0.1);
    phase_next("look at the grasp", [this, from_end, take_along, approach_back, approach_up, approach_s, k] {
      look_at_grasp(from_end, take_along, approach_back, approach_up, approach_s, k);
    });
  }

  void look_at_grasp(int from_end, double take_along, double approach_back, double approach_up, double approach_s, int k) {
    {
      // The tail is held where it was aimed at, or at most a link nearer the knot: held further
      // in, too little tail comes through the loop and the throw does not form (seen in the
      // single throw: 4 of 5 grasps two links in tied nothing).
      const int aimed = nodes - 1 - from_end;
      int held_node = held[0];
      if (held_node >= aimed - 1) return;
      // Anything but the tail (the long end, the wrap) is let go and the tail taken afresh.
      const bool tail = held_node > hole_node + 4;
      if (!tail) held_node = -1;
      if (log.retried_grasps >= kMaxGraspRetries * (k + 1)) {
        note("throw " + std::to_string(k + 1) + ": the tail is not taken where aimed; goes on");
        return;
      }
      ++log.retried_grasps;
      note("throw " + std::to_string(k + 1) + (held[0] < 0 ? ": missed the tail" : !tail ? ": took the long end, not the tail" : ": took the tail too far in") +
           "; takes it again");
      Hand& l = hands[0];
      if (held_node >= 0) {
        // Held too far in: the jaws open a little where they are and close again on the aimed
        // node, without backing out through the loop (backed out, they took the wrap instead).
        const int target = std::min(nodes - 2, aimed + std::min(2, aimed - held_node - 1));
        jaws(0, kHold + 0.2, 0.15);
        live_line(0, [this, target, take_along] {
          const Vec3 node = thread[static_cast<std::size_t>(target)];
          return Vec3(node - hands[0].axis_at(node) * (take_along - hands[0].grip_along));
        }, 0.25);
        jaws(0, kHold, 0.2);
        hold(0, 0.1);
        phase_next("look at the grasp", [this, from_end, take_along, approach_back, approach_up, approach_s, k] {
          look_at_grasp(from_end, take_along, approach_back, approach_up, approach_s, k);
        });
        return;
      }
      jaws(0, kHold + 0.35, 0.15);  // past release_above: what it holds is let go
      line(0, l.grip - l.axis_at(l.grip) * std::max(approach_back, 0.004) + Vec3(0, 0, 0.002), 0.3);
      phase_next("take the tail again", [this, from_end, take_along, approach_back, approach_up, approach_s, k] {
        take_tail(from_end, take_along, approach_back, approach_up, approach_s, k, false);
      });
    }
  }

  // How hard a throw is drawn, and the errors of the draw (loose, torn).
  struct Draw {
    double stop_force;
    Vec3 beyond;  // m further along the pull than the plan's point
  };
  Draw draw_for(int k, const Vec3& direction) {
    double target = skill.target_tension_N * (1 + skill.overshoot * rng.uniform());
    double extra = 0.004;
    if (rng.chance(skill.air_knot)) {
      target = 0.1 * skill.target_tension_N;
      extra = 0;
      log.air_knot = true;
      note("throw " + std::to_string(k + 1) + ": left loose");
    } else if (rng.chance(skill.tear)) {
      target = 1e3;
      extra = 0.04;
      log.tear_pull = true;
      note("throw " + std::to_string(k + 1) + ": pulled on hard");
    }
    return {target, extra * direction.normalized()};
  }

  void lay_down(int k, const Vec3& pull_left, const Vec3& pull_right, double duration, bool together) {
    const Vec3 dir_r = pull_right - grip_after(1);
    const Draw draw = draw_for(k, dir_r);
    if (together) {
      line(0, pull_left, duration, 1.5 * draw.stop_force);
      line(1, pull_right + draw.beyond, duration, draw.stop_force);
    } else {
      line(1, pull_right + draw.beyond, duration, draw.stop_force);
    }
    hold(0, 0.3);
    hold(1, 0.3);
    look_at_throw(k, pull_right);
  }

  // After a throw is laid down: the loop must have come off the left's jaws over the tail. If it
  // is still round them (seen: the thread winds round the jaws), the right gives slack, the left
  // backs out further along its axis with the tail, and the right draws the throw down again.
  void look_at_throw(int k, const Vec3& pull_right, int tries = 0) {
    phase_next("look at the throw", [this, k, pull_right, tries] {
      if (std::abs(wrap_angle()) < 2 * M_PI * 0.8) return;
      if (tries >= 2) {
        note("throw " + std::to_string(k + 1) + ": the loop stays on the jaws; goes on");
        return;
      }
      ++log.rewraps;
      note("throw " + std::to_string(k + 1) + ": the loop is still on the jaws; slides it off");
      const Vec3 g = grip_after(0);
      const Vec3 jaws_centre = g + hands[0].axis_at(g) * hands[0].grip_along;
      line(1, grip_after(1) + 0.4 * (jaws_centre - grip_after(1)), 0.5);
      hold(0, 0.2);
      line(0, g - hands[0].axis_at(g) * 0.008 + Vec3(0, 0, 0.002), 0.6);
      phase_next("draw it down again", [this, k, pull_right, tries] {
        const Draw draw = draw_for(k, pull_right - grip_after(1));
        line(1, pull_right + draw.beyond, 1.0, draw.stop_force);
        hold(0, 0.3);
        hold(1, 0.3);
        look_at_throw(k, pull_right, tries + 1);
      });
    });
  }

  void hesitate() {
    if (skill.hesitation_rate > 0 && rng.chance(skill.hesitation_rate)) {
      hold(0, skill.hesitation_s);
      hold(1, skill.hesitation_s);
    }
  }

  // ---------------------------------------------------------------- throws
  // Every first throw starts with the right closing on the long end where it holds it.
  void take_long_end() {
    phase("take the long end", [this] {
      jaws(1, kHoldRight, 0.15);
      hold(1, 0.1);
    });
  }

  // After the C-loop's wrap and its slack: the long end's loop must be pierced by the left's axis
  // (loop_piercings: 2 after every wrap that went on to tie, over 40 seeds of both scenes; 1 when
  // the orbit slipped off the jaws' tips and no knot formed, docs/ties.md "The wrap looked at").
  // Less, the right winds once more in the same sense, each time kRewrapTowardHinge nearer the
  // left's hinge, and gives the slack again; at most twice.
  void look_at_cloop(const PlannedThrow& t, std::shared_ptr<Vec3> centre, std::shared_ptr<double> sense, int tries) {
    phase("look at the wrap", [this, t, centre, sense, tries] {
      if (std::abs(loop_piercings(0.03)) >= 2) return;
      if (tries >= 2) {
        note("throw 1: the wrap does not hold on the jaws; goes on");
        return;
      }
      ++log.rewraps;
      note("throw 1: the orbit slipped off the jaws; wraps again nearer the hinge");
      const CLoop& c = cloop;
      *centre = circle_left_jaws(c.wrap_along - kRewrapTowardHinge * (tries + 1), c.orbit, *sense * 2 * M_PI, 0.3, 1.2 + 0.6 * t.wraps);
      std::deque<Phase> rest;
      rest.swap(phases);
      phase("slack", [this, centre, c] { line(1, grip_after(1) + c.slack * (*centre - grip_after(1)), 0.3); });
      look_at_cloop(t, centre, sense, tries + 1);
      for (Phase& p : rest) phases.push_back(std::move(p));
    });
  }

  void first_cloop(const PlannedThrow& t) {
    const CLoop& c = cloop;
    take_long_end();
    auto centre = std::make_shared<Vec3>();
    auto sense = std::make_shared<double>(1.0);
    phase("wrap", [this, t, centre, sense, c] {
      hesitate();
      *sense = orbit_sense(t, 0);
      const double turn = *sense * (2 * M_PI * t.wraps + 60 * M_PI / 180);
      // Slower than the searched script's 1.1 s: at that pace half the
      // varied hands' orbits slipped off the jaw tips before the wrap caught (seen in the wrap angle).
      *centre = circle_left_jaws(c.wrap_along, c.orbit, turn, 0.4, 1.2 + 0.6 * t.wraps);
    });
    phase("slack", [this, centre, c] { line(1, grip_after(1) + c.slack * (*centre - grip_after(1)), 0.3); });
    look_at_cloop(t, centre, sense, 0);
    phase("open", [this, centre, c] {
      jaws(0, c.open, 0.2);
      line(1, grip_after(1) + c.slack * (*centre - grip_after(1)), 0.2);
    });
    phase("take the tail", [this, c] {
      hesitate();
      take_tail(c.stub, c.take_along, 0.008, 0.0, 0.35, 0);
    });
    phase("draw through", [this, c] {
      const bool drop = rng.chance(skill.dropped_tail);
      if (drop) log.dropped_tail = true, note("throw 1: the tail slips out");
      jaws(0, drop ? kDropped : c.hold_tight, 0.1);
      line(0, origin + c.pull_left, 1.2);
    });
    phase("lay down", [this, c] { lay_down(0, origin + c.pull_left, origin + c.pull_right, 1.2, false); });
  }

  void first_double(const PlannedThrow& t) {
    const DoubleFirst& p = double_first;
    take_long_end();
    phase("to the tail", [this, p] {
      const Vec3 target = tail_node(p.stub);
      const Vec3 d = hands[0].axis_at(target);
      const Vec3 grip_at = target - d * (p.take_along - hands[0].grip_along);
      const Vec3 up = (Vec3::UnitZ() - d * d.z()).normalized();
      line(0, grip_at - d * p.pre_back + up * p.pre_up, 0.6);
    });
    auto centre = std::make_shared<Vec3>();
    phase("wrap", [this, t, p, centre] {
      hesitate();
      const double turn = orbit_sense(t, 0) * (2 * M_PI * t.wraps + p.over_deg * M_PI / 180);
      *centre = circle_left_jaws(p.wrap_at, p.orbit, turn, 0.4, 0.6 + 0.5 * t.wraps);
    });
    phase("slack", [this, centre, p] { line(1, grip_after(1) + p.slack * (*centre - grip_after(1)), 0.3); });
    phase("take the tail", [this, p] {
      jaws(0, p.open, 0.2);
      take_tail(p.stub, p.take_along, 0.0, 0.0, 0.1, 0);
    });
    phase("draw through", [this, p] {
      const bool drop = rng.chance(skill.dropped_tail);
      if (drop) log.dropped_tail = true, note("throw 1: the tail slips out");
      jaws(0, drop ? kDropped : p.hold_tight, 0.1);
      line(0, origin + Vec3(p.pull_left_x, -0.004, 0.008), 1.2);
      hold(1, 0.1);
      line(1, grip_after(1) + p.feed * (hole_long - grip_after(1)), 0.6);
    });
    phase("lay down", [this, p] {
      lay_down(0, origin + Vec3(p.pull_left_x, -0.004, 0.008), origin + Vec3(p.pull_right_x, 0.004, 0.008), 1.2, false);
    });
  }

  // After a held wrap and its slack: the long end must wind round the left's shaft as many times as
  // the throw has wraps. Fewer (a wrap slid off as the orbit ended or in the slack), the right
  // winds once more round the same place and gives the slack again; at most twice.
  void look_at_wrap(const PlannedThrow& t, int k, std::shared_ptr<Vec3> centre, std::shared_ptr<double> sense, int tries,
                    double along, double radius, double slack) {
    phase("look at the wrap", [this, t, k, centre, sense, tries, along, radius, slack] {
      const int count = std::abs(loop_piercings(kShaftInside));
      if (count >= t.wraps) return;
      if (tries >= 2) {
        note("throw " + std::to_string(k + 1) + ": the wrap does not hold on the shaft; goes on");
        return;
      }
      ++log.rewraps;
      note("throw " + std::to_string(k + 1) + ": " + std::to_string(count) + " round the shaft; wraps again");
      *centre = circle_left_jaws(along, radius, *sense * 2 * M_PI, 0.3, 1.8);  // the way the orbit went, right or wrong
      // Queue: slack, then look again (before what follows).
      std::deque<Phase> rest;
      rest.swap(phases);
      phase("slack", [this, centre, slack] { line(1, grip_after(1) + slack * (*centre - grip_after(1)), 0.3); });
      look_at_wrap(t, k, centre, sense, tries + 1, along, radius, slack);
      for (Phase& p : rest) phases.push_back(std::move(p));
    });
  }

  // The double first throw on a long tail, the held way (docs/ties.md, "The double first throw held"):
  // the left takes the tail first and lifts it clear of the pad; the right winds the long end twice
  // round the left's shaft just behind the hinge; after the slack the wraps are counted and made
  // again if they slid off; the left draws back along its axis until the loop has slid off its jaws
  // onto the tail, while the right gives way; both lay the throw down. The C-loop's double (the
  // orbit first, the tail taken after) tied 0 of 8 expert seeds on the long-end scene: the left's
  // draw through the double loop tore the long end's stub in the right's jaws.
  void first_double_held(const PlannedThrow& t) {
    const CLoop& c = cloop;
    take_long_end();
    phase("take the tail", [this, c] {
      hesitate();
      jaws(0, c.open, 0.2);
      take_tail(c.stub, c.take_along, 0.008, 0.0, 0.6, 0);
    });
    phase("lift the tail", [this, c] {
      jaws(0, c.hold_tight, 0.1);
      const Vec3 want(-0.010, -0.005, 0.020);
      const double reach = std::min(want.norm(), (grip_after(0) - origin).norm());
      line(0, origin + reach * want.normalized(), 0.8);
    });
    auto centre = std::make_shared<Vec3>();
    auto sense = std::make_shared<double>(1.0);
    phase("wrap", [this, t, centre, sense] {
      *sense = orbit_sense(t, 0);
      const double turn = *sense * (2 * M_PI * t.wraps + kHeldDoubleOverDeg * M_PI / 180);
      *centre = circle_left_jaws(kHeldDoubleAlong, cloop.orbit, turn, 0.5, 1.8 + 0.6 * (t.wraps - 1));
    });
    phase("slack", [this, centre] { line(1, grip_after(1) + kHeldDoubleSlack * (*centre - grip_after(1)), 0.3); });
    look_at_wrap(t, 0, centre, sense, 0, kHeldDoubleAlong, cloop.orbit, kHeldDoubleSlack);
    phase("draw through", [this] {
      // At 15 mm in 0.8 s (the held later throw's pace), up to kHeldDoubleDraw.
      const Vec3 g = grip_after(0);
      line(0, g - hands[0].axis_at(g) * kHeldDoubleDraw, 0.8 * kHeldDoubleDraw / 0.015);
      hands[0].moves.back().until = [this] { return loop_piercings(kShaftInside) == 0; };
      give_way(1, kGiveWay, [this] { return hands[0].idle(); });
    });
    phase("lay down", [this, c] {
      look_at_knot(0);
      lay_down(0, origin + c.pull_left, origin + c.pull_right, 1.2, true);
    });
  }

  void later(const PlannedThrow& t, int k, const LaterThrow& p) {
    const Vec3 knot = origin + Vec3(0.004, 0, 0.003);
    phase("let the tail go", [this, p, knot, k] {
      hesitate();
      line(1, grip_after(1) + p.ease * (knot - grip_after(1)), 0.3);
      note("throw " + std::to_string(k + 1) + ": lets the tail go");
    });
    phase("back off", [this] {
      jaws(0, 1.0, 0.15);
      const Vec3 g = grip_after(0);
      line(0, g - hands[0].axis_at(g) * kReleaseBack, 0.5);
      line(0, g - hands[0].axis_at(g) * kReleaseBack + Vec3(0, 0, kReleaseLift), 0.3);
      jaws(0, 0.0, 0.2);
      hold(0, kReleaseDwell);
    });
    phase("over the knot", [this, p, knot] {
      const Vec3 centre0 = knot + p.wrap_off;
      const Vec3 d = hands[0].axis_at(centre0);
      line(0, centre0 + d * (hands[0].grip_along - p.wrap_along), 0.5);
    });
    auto centre = std::make_shared<Vec3>();
    phase("wrap", [this, t, k, p, centre] {
      hesitate();
      const double turn = orbit_sense(t, k) * (2 * M_PI * t.wraps + p.over_deg * M_PI / 180);
      *centre = circle_left_jaws(p.wrap_along, p.orbit, turn, 0.5, 1.8 + 0.6 * (t.wraps - 1));
    });
    phase("slack", [this, p, centre] { line(1, grip_after(1) + p.slack * (*centre - grip_after(1)), 0.3); });
    phase("open", [this, p] {
      jaws(0, p.open, 0.2);
      hold(0, 0.2);
      hold(1, 0.4);
    });
    phase("take the tail", [this, p, knot, k] {
      line(1, grip_after(1) + p.feed * (knot - grip_after(1)), 0.8);
      take_tail(p.take, hands[0].grip_along, kTakeBackOff, p.approach_dz, 0.5, k);
    });
    phase("draw through", [this, p, k] {
      const bool drop = rng.chance(skill.dropped_tail);
      if (drop) log.dropped_tail = true, note("throw " + std::to_string(k + 1) + ": the tail slips out");
      jaws(0, drop ? kDropped : 0.2, 0.1);
      const Vec3 g = grip_after(0);
      line(0, g - hands[0].axis_at(g) * p.back, 0.8);
    });
    phase("lay down", [this, p, k, knot] { lay_down(k, knot + (p.pull_left - Vec3(0.004, 0, 0.003)), knot + (p.pull_right - Vec3(0.004, 0, 0.003)), 1.0, true); });
  }

  // A later throw with the tail held through the wrap, for a long tail. Let go, a long tail springs
  // up from the knot 10 mm or more, into the path of the right's orbit, which carries it off: in 6
  // of 8 seeds of the square knot on the long-end scene the released tail's end moved 30-40 mm
  // during the second wrap, and those seeds tied no second throw (the seed whose tail stayed down
  // did). So the left keeps the tail and lifts it clear of the knot; the right wraps the long end
  // round the left's shaft just behind the jaws (behind the grasp, so the tail's stub in the jaws is
  // not caught: round the jaws themselves the orbit tore the stub in 5 of 6 seeds); the left draws
  // back until the loop has slid off its jaws onto the tail, while the right gives way to the pull;
  // and both lay the throw down. Topologically the same throw as wrapping the empty jaws and taking
  // the tail after.
  void later_held(const PlannedThrow& t, int k, const LaterThrow& p) {
    const Vec3 knot = origin + Vec3(0.004, 0, 0.003);
    phase("ease the tail", [this] {
      if (drag[0] < kEaseBelow) return;
      give_way(0, 0.5, [this] { return drag[0] < kEaseBelow; });
      hands[0].moves.back().duration = 1.0;  // s: a bound
    });
    phase("lift the tail", [this, p, knot] {
      hesitate();
      // Up and to the left of the knot, no further from it than the tail reaches now (further, it
      // pulls the tail back through the first throw).
      const Vec3 want(-0.010, -0.005, 0.020);
      const double reach = std::min(want.norm(), (grip_after(0) - knot).norm());
      line(0, knot + reach * want.normalized(), 0.8);
      line(1, grip_after(1) + p.ease * (knot - grip_after(1)), 0.3);
    });
    auto centre = std::make_shared<Vec3>();
    phase("wrap", [this, t, k, p, centre] {
      const double turn = orbit_sense(t, k) * (2 * M_PI * t.wraps + p.over_deg * M_PI / 180);
      *centre = circle_left_jaws(kHeldWrapAlong, p.orbit, turn, 0.5, 1.8 + 0.6 * (t.wraps - 1));
    });
    phase("slack", [this, p, centre] { line(1, grip_after(1) + p.slack * (*centre - grip_after(1)), 0.3); });
    phase("draw through", [this, p] {
      // As far as the loop needs to come off: the searched script's pace (p.back in 0.8 s), up to
      // kHeldDraw.
      const Vec3 g = grip_after(0);
      line(0, g - hands[0].axis_at(g) * kHeldDraw, 0.8 * kHeldDraw / p.back);
      hands[0].moves.back().until = [this] { return loop_piercings(kShaftInside) == 0; };
      give_way(1, kGiveWay, [this] { return hands[0].idle(); });
    });
    phase("lay down", [this, p, k, knot] {
      look_at_knot(k);
      lay_down(k, knot + (p.pull_left - Vec3(0.004, 0, 0.003)), knot + (p.pull_right - Vec3(0.004, 0, 0.003)), 1.0, true);
    });
  }

  // What the throw made, for the log (runs after look_at_throw, which lay_down queues before it).
  void look_at_knot(int k) {
    phase_next("look at the knot", [this, k] {
      const KnotType seen = knot_now();
      note("throw " + std::to_string(k + 1) + ": the knot is " + (seen == knot_after(k) ? "as planned, " : "not as planned, ") + std::string(to_string(seen)));
    });
  }

  void plan_throws() {
    const auto& throws = plan.throws;
    if (throws[0].wraps == 2 && long_tail) first_double_held(throws[0]);
    else if (throws[0].wraps == 2) first_double(throws[0]);
    else first_cloop(throws[0]);
    for (std::size_t k = 1; k < throws.size(); ++k) {
      const bool alternates = throws[k].right != throws[k - 1].right;
      // After a held double the knot lies where a C-loop's does (the same lay-down), so the second
      // throw is the square's or the granny's (the searched double's kSurgeonSecond: 0 of 12).
      const bool searched_double = throws[0].wraps == 2 && !long_tail;
      const LaterThrow& p = k >= 2 ? kFlsThird : searched_double ? kSurgeonSecond : alternates ? kSquareSecond : kGrannySecond;
      if (long_tail) later_held(throws[k], static_cast<int>(k), p);
      else later(throws[k], static_cast<int>(k), p);
    }
    phase("done", [this] {
      hold(0, 0.2);
      hold(1, 0.2);
    });
  }

  // ---------------------------------------------------------------- each tick
  void observe(const engine::RealtimeLoop& loop) {
    now = loop.time();
    thread = loop.state().position;
    torn = !loop.state().parted.empty();
    for (int i = 0; i < 2; ++i) {
      held[static_cast<std::size_t>(i)] = loop.held_node(i);
      // What the hand feels of the thread: its pull on the jaws and what presses on the instrument
      // (the coupling's own lag is not the knot's tension).
      double f = loop.force_sent(i).tip_force_D.norm();
      if (const physics::Environment* env = loop.environment(); env && i < env->instrument_count()) {
        const physics::InstrumentFeedback& fb = env->grasp().instruments[static_cast<std::size_t>(i)];
        f = (fb.force + fb.contact_force).norm();
        Vec3& v = felt_vector[static_cast<std::size_t>(i)];
        v += 0.1 * (fb.force + fb.contact_force - v);
      }
      double& felt_i = felt[static_cast<std::size_t>(i)];
      felt_i += 0.1 * (f - felt_i);  // about 10 ms at 1 kHz
      // And the drag of the thread in the jaws: the tension of the links beside the held node
      // (a stub caught in a sliding loop tugs at the jaws though the grasp force stays low).
      double pull = 0;
      const int h = held[static_cast<std::size_t>(i)];
      if (h >= 0) {
        const physics::ThreadModel& model = loop.simulator().model();
        for (int link = std::max(0, h - 3); link <= std::min(model.node_count - 2, h + 2); ++link) {
          if (loop.state().intact(link)) pull = std::max(pull, physics::link_tension(model, loop.state(), link));
        }
      }
      drag[static_cast<std::size_t>(i)] = pull;
      log.peak_felt_N = std::max(log.peak_felt_N, f);
    }
    if (finished) return;
    if (skill.give_up_s > 0 && now >= skill.give_up_s) {
      log.gave_up = true;
      note("gives up");
      finish();
      return;
    }
    for (Hand& h : hands) advance(h, now);
    while (hands[0].idle() && hands[1].idle()) {
      if (phases.empty()) {
        finish();
        return;
      }
      Phase p = std::move(phases.front());
      phases.pop_front();
      if (p.name != "look at the grasp" && p.name != "look at the throw" && p.name != "look at the knot" && p.name != "look at the wrap") {
        // What the trainee sees as the phase starts: the wrap round the left's jaws, the grasps.
        char seen[128];
        std::snprintf(seen, sizeof seen, " (wrap %.2f turns, %d through the loop; left holds %d, right %d)", std::abs(wrap_angle()) / (2 * M_PI),
                      loop_piercings(0.03), held[0], held[1]);
        note(p.name + seen);
      }
      p.begin();
      for (Hand& h : hands) advance(h, now);
    }
    for (Hand& h : hands) h.sample = sample_of(h, now);
  }

  void finish() {
    finished = true;
    for (Hand& h : hands) {
      h.moves.clear();
      h.sample = sample_of(h, now);
    }
  }
};

namespace policy_detail {

hw::ReadStatus PolicyDevice::read(double t_now_s, hw::DeviceSample& sample) {
  sample = impl_.hands[static_cast<std::size_t>(index_)].sample;
  sample.timestamp_s = t_now_s;
  return impl_.finished ? hw::ReadStatus::end_of_stream : hw::ReadStatus::ok;
}

}  // namespace policy_detail

TyingPolicy::TyingPolicy(const engine::Scene& scene, ThrowPlan plan, SkillProfile skill, std::uint64_t seed)
    : impl_(std::make_unique<Impl>(scene, std::move(plan), std::move(skill), seed)) {}
TyingPolicy::~TyingPolicy() = default;
hw::InstrumentDevice* TyingPolicy::device(int instrument) { return impl_->devices[static_cast<std::size_t>(instrument)].get(); }
void TyingPolicy::observe(const engine::RealtimeLoop& loop) { impl_->observe(loop); }
bool TyingPolicy::done() const { return impl_->finished; }
const PolicyLog& TyingPolicy::log() const { return impl_->log; }
const ThrowPlan& TyingPolicy::plan() const { return impl_->plan; }
const SkillProfile& TyingPolicy::skill() const { return impl_->skill; }
double TyingPolicy::max_duration() const {
  // An expert's throw takes 5-8 s; at the profile's slowest tempo, with a hesitation before every
  // phase and every retry, 60 s a throw is well above it: the session ends by the policy, and by
  // this clock only if the policy never finishes.
  const SkillProfile& s = impl_->skill;
  return static_cast<double>(impl_->plan.throws.size()) * 60.0 * s.tempo * (1 + s.tempo_jitter) * (1 + s.hesitation_s);
}

TieResult run_tie(const std::string& scene_path, const ThrowPlan& plan, const SkillProfile& skill, std::uint64_t seed,
                  SessionSpec base) {
  const engine::Scene scene = engine::load_scene(scene_path);
  TyingPolicy policy(scene, plan, skill, seed);
  base.scene_path = scene_path;
  attach_policy(base, policy);
  TieResult result;
  result.session = run_session(base);
  result.log = policy.log();
  result.plan = plan;
  bool broken = false;
  for (const auto& e : result.session.events) broken = broken || e.kind == hw::EventKind::breakage;
  result.as_planned = result.session.knot.final.type == plan.knot && !broken && result.session.stats.physics_faults == 0;
  return result;
}

SkillProfile steady_hand_profile() {
  SkillProfile steady = expert_profile();
  steady.name = "steady";
  steady.tempo_jitter = 0;
  steady.tremor_m = 0;
  steady.wander_m = 0;
  steady.aim_m = 0;
  steady.overshoot = 0;
  return steady;
}

std::array<std::shared_ptr<const hw::ReferencePath>, 2> planned_reference(const std::string& scene_path, const ThrowPlan& plan,
                                                                          double tick, SessionSpec base) {
  // The tip as the loop reads it each tick (the device's sample after the guard), from tick 0.
  std::array<std::vector<Vec3>, 2> tips;
  auto user = std::move(base.on_tick);
  base.on_tick = [&tips, user](const engine::RealtimeLoop& loop) {
    for (int i = 0; i < 2; ++i) {
      if (loop.has_device(i)) tips[static_cast<std::size_t>(i)].push_back(hw::tip_position_D(loop.sample(i)));
    }
    if (user) user(loop);
  };
  base.loop.tick = tick;
  run_tie(scene_path, plan, steady_hand_profile(), 0, std::move(base));
  std::array<std::shared_ptr<const hw::ReferencePath>, 2> paths;
  for (std::size_t i = 0; i < 2; ++i) {
    if (tips[i].empty()) continue;
    paths[i] = std::make_shared<const hw::ReferencePath>(
        hw::reference_from_points(std::move(tips[i]), tick, std::string(kPlannedReference) + plan.text));
  }
  return paths;
}

void attach_policy(SessionSpec& spec, TyingPolicy& policy) {
  spec.devices = {"", ""};
  spec.device_objects = {policy.device(0), policy.device(1)};
  auto user = std::move(spec.on_tick);
  spec.on_tick = [&policy, user](const engine::RealtimeLoop& loop) {
    policy.observe(loop);
    if (user) user(loop);
  };
  spec.max_duration = std::min(spec.max_duration, policy.max_duration());
  spec.loop.couple_instruments = true;
}

}  // namespace lapknot::training
