// The needle exercises of the bundled curriculum end to end: scene and scripted trajectory files
// through run_session and assess_session, scored under the exercises' own rubrics. An attempt that
// does nothing must fail for what the exercise asks (no hand-off, no new punctures), not pass on
// time alone; the scene's pre-made stitch must not count as the trainee's punctures.
// Also what replay makes of crafted recordings (issue 28.9).
#include "lapknot/training/attempt.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "lapknot/assess/error_metrics.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/hw/recording.hpp"
#include "lapknot/training/session.hpp"

using namespace lapknot;

namespace {
const std::string kRoot = LAPKNOT_SOURCE_DIR;

const curriculum::Curriculum& fls() {
  static const curriculum::Curriculum c = curriculum::load_curriculum(kRoot + "/data/curricula/fls-knot-tying.json");
  return c;
}

training::SessionResult attempt(const std::string& scene, const std::string& left, const std::string& right) {
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/" + scene;
  spec.devices = {"scripted:" + kRoot + "/data/trajectories/" + left, "scripted:" + kRoot + "/data/trajectories/" + right};
  spec.max_duration = 20;
  return training::run_session(spec);
}

training::SessionResult handoff(const std::string& level) {
  return attempt("needle-handoff.json", "needle-handoff-" + level + "-left.json", "needle-handoff-" + level + "-right.json");
}

// The expert's and the novice's hand-offs, each run once per process for the tests that need it (a
// copy each: assessing may add to it). Those tests are one ctest test (tests/training/CMakeLists.txt,
// TOGETHER), so each hand-off runs once.
training::SessionResult expert_handoff() {
  static const training::SessionResult session = handoff("expert");
  return session;
}

training::SessionResult novice_handoff() {
  static const training::SessionResult session = handoff("novice");
  return session;
}

// The scene's instruments held where the scene puts them (the stitched scenes share their poses).
training::SessionResult do_nothing(const std::string& scene) {
  return attempt(scene, "knot-tying-hold-left.json", "knot-tying-hold-right.json");
}

const assess::CriterionResult& criterion(const assess::ScoreResult& score, const std::string& metric) {
  const auto it = std::find_if(score.criteria.begin(), score.criteria.end(),
                               [&](const assess::CriterionResult& c) { return c.criterion.metric == metric; });
  if (it == score.criteria.end()) throw std::runtime_error("the rubric has no criterion on " + metric);
  return *it;
}

int needle_grasps(const assess::AttemptTrace& trace, int instrument) {
  return static_cast<int>(std::count_if(trace.events.begin(), trace.events.end(), [&](const assess::Event& e) {
    return e.kind == assess::EventKind::grasp && e.object == assess::GraspedObject::needle && e.instrument == instrument;
  }));
}
// Times the jaws closed (opening down through 0.1) in a track.
int closings(const assess::InstrumentTrack& track) {
  int count = 0;
  for (std::size_t k = 1; k < track.size(); ++k) count += track.jaw_opening[k - 1] >= 0.1 && track.jaw_opening[k] < 0.1;
  return count;
}
}  // namespace

TEST(NeedleHandoff, TheExpertHandsTheNeedleLeftAndBackAndPasses) {
  const curriculum::Exercise& exercise = *fls().find("needle-handoff");
  auto session = expert_handoff();
  EXPECT_EQ(session.stats.physics_faults, 0u);
  // The scene's own hold counts as the right's first grasp; then one grasp by each hand.
  EXPECT_EQ(needle_grasps(session.trace, 0), 1);
  EXPECT_EQ(needle_grasps(session.trace, 1), 2);
  const auto a = training::assess_session(session, exercise);
  EXPECT_EQ(*a.metrics.value("needle.transfers"), 2.0);
  EXPECT_EQ(*a.metrics.value("needle.drops"), 0.0);
  EXPECT_EQ(*a.metrics.value("right.holds_needle_at_end"), 1.0);
  EXPECT_TRUE(a.score.passed) << assess::to_json_text(a.score);
}

TEST(NeedleHandoff, DoingNothingFailsForWantOfHandOffsNotForTime) {
  const curriculum::Exercise& exercise = *fls().find("needle-handoff");
  auto session = do_nothing("needle-handoff.json");
  const auto a = training::assess_session(session, exercise);
  EXPECT_FALSE(a.score.passed);
  EXPECT_EQ(*a.metrics.value("needle.transfers"), 0.0);
  EXPECT_FALSE(criterion(a.score, "needle.transfers").passed);
  EXPECT_TRUE(criterion(a.score, "time").passed);                      // what the old rubric checked alone
  EXPECT_TRUE(criterion(a.score, "right.holds_needle_at_end").passed);  // it never left the driver
}

TEST(NeedleHandoff, TheNoviceIsSlowerAndTravelsFurtherThanTheExpert) {
  const curriculum::Exercise& exercise = *fls().find("needle-handoff");
  auto expert = expert_handoff();
  auto novice = novice_handoff();
  EXPECT_EQ(novice.stats.physics_faults, 0u);
  const auto a = training::assess_session(expert, exercise);
  const auto b = training::assess_session(novice, exercise, &expert.trace);
  // The novice's left jaws closed twice, the expert's once; the missed close took nothing: still
  // one needle grasp by the left and two hand-offs.
  EXPECT_EQ(closings(novice.trace.instruments[0]), 2);
  EXPECT_EQ(closings(expert.trace.instruments[0]), 1);
  EXPECT_EQ(needle_grasps(novice.trace, 0), 1);
  EXPECT_EQ(*b.metrics.value("needle.transfers"), 2.0);
  // Twice as slow by script; the wobble and the missed close add path on top of the same moves.
  EXPECT_GT(*b.metrics.value("time"), 1.5 * *a.metrics.value("time"));
  EXPECT_GT(*b.metrics.value("total.path_length"), *a.metrics.value("total.path_length"));
  EXPECT_GT(*b.metrics.value("economy.time"), 1.5);
  EXPECT_GT(a.score.score, b.score.score);
}

TEST(NeedlePass, DoingNothingFailsForWantOfPuncturesAndThePreMadeStitchIsNotCounted) {
  const curriculum::Exercise& exercise = *fls().find("needle-pass");
  auto session = do_nothing("needle-pass.json");
  // The loop still reports the scene's stitch, marked as pre-made; the trace's punctures omit it.
  int premade = 0, punctures = 0;
  for (const auto& e : session.trace.events) {
    punctures += e.kind == assess::EventKind::puncture;
    premade += e.kind == assess::EventKind::puncture && e.premade;
  }
  EXPECT_EQ(punctures, 2);
  EXPECT_EQ(premade, 2);
  EXPECT_TRUE(session.trace.puncture_positions.empty());
  const auto a = training::assess_session(session, exercise);
  EXPECT_FALSE(a.score.passed);
  EXPECT_EQ(*a.metrics.value("puncture.count"), 0.0);
  EXPECT_FALSE(criterion(a.score, "puncture.count").passed);
  EXPECT_FALSE(criterion(a.score, "puncture.error_max").measured);
}

// The scripted pass (tools/make_needle_trajectories.py) through the full environment: the exit
// puncture takes the thread only when the swage comes out through it (before the environment fixed
// that, the exit took the thread at the swage as soon as the tip was out, and the step blew up).
TEST(NeedlePass, TheScriptedPassPuncturesNearBothMarksAndPasses) {
  const curriculum::Exercise& exercise = *fls().find("needle-pass");
  auto session = attempt("needle-pass.json", "knot-tying-hold-left.json", "needle-pass-expert-right.json");
  EXPECT_EQ(session.stats.physics_faults, 0u);
  // In at the entry mark, out at the exit mark: two new punctures besides the scene's two.
  ASSERT_EQ(session.trace.puncture_positions.size(), 2u);
  std::vector<bool> entry;
  for (const auto& e : session.trace.events) {
    if (e.kind == assess::EventKind::puncture && !e.premade) entry.push_back(e.detail.starts_with("entry"));
  }
  EXPECT_EQ(entry, (std::vector<bool>{true, false}));
  const auto a = training::assess_session(session, exercise);
  EXPECT_EQ(*a.metrics.value("puncture.count"), 2.0);
  // The tip's path is scripted 0.5 mm beside the marks (the scene's thread runs through them),
  // to 10 um; 0.05 mm is left for the crossing found between two 1 ms tip positions and for the
  // keyframes' interpolation (each puncture is a few microns off the path in a run).
  EXPECT_NEAR(*a.metrics.value("puncture.error_max"), 0.5, 0.05);
  EXPECT_NEAR(*a.metrics.value("puncture.error_mean"), 0.5, 0.05);
  EXPECT_LT(*a.metrics.value("tissue.force_peak"), 2.5);
  EXPECT_TRUE(a.score.passed) << assess::to_json_text(a.score);
}

// The error counts (issue 22.3) on the bundled scripted hand-offs: the expert drops, misses and
// re-grasps nothing; the novice's one early close
// (tools/make_needle_trajectories.py: "closes once too early, with the arc still beyond its
// jaws") is its one missed grasp, and it still hands over twice.
TEST(ErrorCounts, TheExpertsHandOffHasNoErrorsAndTheNovicesEarlyCloseIsItsOneMissedGrasp) {
  const curriculum::Exercise& exercise = *fls().find("needle-handoff");
  auto expert = expert_handoff();
  const auto a = training::assess_session(expert, exercise);
  EXPECT_EQ(*a.metrics.value("needle.transfers"), 2.0);
  EXPECT_EQ(*a.metrics.value("needle.drops"), 0.0);
  EXPECT_EQ(*a.metrics.value("thread.drops"), 0.0);
  for (const std::string side : {"left", "right"}) {
    EXPECT_EQ(*a.metrics.value(side + ".missed_grasps"), 0.0) << side;
    EXPECT_EQ(*a.metrics.value(side + ".regrasps"), 0.0) << side;
  }
  // The scene has instrument bodies, so collisions are measured. The scripts were written without
  // contact between the instruments (the physics has none): the grasper's jaws, opening beside the
  // driver's, overlap it by 2.3 mm, and that shows. What must hold: an overlap is an episode.
  const double collisions = *a.metrics.value("instruments.collisions");
  ASSERT_TRUE(std::isfinite(collisions));
  EXPECT_EQ(collisions >= 1, *a.metrics.value("instruments.closest_gap") < 0);
  EXPECT_EQ(*a.metrics.value("tissue.excess_force_episodes"), 0.0);  // nothing touches the pad

  auto novice = novice_handoff();
  const auto b = training::assess_session(novice, exercise);
  EXPECT_EQ(closings(novice.trace.instruments[0]), 2);
  EXPECT_EQ(*b.metrics.value("left.missed_grasps"), 1.0);
  EXPECT_EQ(*b.metrics.value("right.missed_grasps"), 0.0);
  EXPECT_EQ(*b.metrics.value("needle.transfers"), 2.0);
  EXPECT_EQ(*b.metrics.value("needle.drops"), 0.0);
}

// The instrument's tip frame from its shaft direction and roll, as physics/instrument.hpp defines
// it: e1 = unit(z x d) (x x d for a vertical d), e2 = d x e1, u = cos(roll) e1 + sin(roll) e2;
// columns u, d x u, d.
Eigen::Matrix3d tool_frame(const assess::Vec3& direction, double roll) {
  const Eigen::Vector3d d = Eigen::Vector3d(direction[0], direction[1], direction[2]).normalized();
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitZ().cross(d);
  if (e1.norm() < 1e-6) e1 = Eigen::Vector3d::UnitX().cross(d);
  e1.normalize();
  const Eigen::Vector3d e2 = d.cross(e1);
  const Eigen::Vector3d u = std::cos(roll) * e1 + std::sin(roll) * e2;
  Eigen::Matrix3d frame;
  frame << u, d.cross(u), d;
  return frame;
}

// The scripted pass's needle angles against an independent reckoning from the script's own poses:
// the driver carries the needle rigidly, so its tip's tangent at time t is the scene's tangent at
// the tip (the arc's end, needle.cpp's frame turned by the scene's orientation) turned by the
// driver's rotation from its first sample to t (from the trace's device direction and roll). The
// measured direction is a chord of the 33-point arc near the tip, 2.1 degrees (half a chord's turn)
// off the tangent at most: 3 degrees allowed. The script drives the tip along a circle but cannot
// turn the needle along it (its comment says so), and the angles show it: about 30 degrees off
// perpendicular at both marks, where the tip's path itself meets the surface at 65.
TEST(ErrorCounts, TheNeedlePassEntersAndExitsAtTheAnglesItsDriverPosesGive) {
  auto session = attempt("needle-pass.json", "knot-tying-hold-left.json", "needle-pass-expert-right.json");
  const auto a = training::assess_session(session, *fls().find("needle-pass"));
  std::ifstream file(kRoot + "/data/scenes/needle-pass.json");
  const nlohmann::json needle = nlohmann::json::parse(file)["environment"]["needle"];
  ASSERT_EQ(needle.value("held_by", ""), "right");
  const double arc = 2 * M_PI * (needle.value("type", "3/8") == "1/2" ? 0.5 : 0.375);
  const auto& q = needle["orientation"];
  const Eigen::Quaterniond orientation(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
  const Eigen::Vector3d tangent0 = orientation.normalized() * Eigen::Vector3d(-std::sin(arc / 2), std::cos(arc / 2), 0);
  const assess::InstrumentTrack& right = session.trace.instruments[1];
  const Eigen::Matrix3d start = tool_frame(right.trocar_direction[0], right.roll[0]);
  ASSERT_EQ(session.trace.puncture_geometry.size(), 2u);
  EXPECT_TRUE(session.trace.puncture_geometry[0].entry);
  EXPECT_FALSE(session.trace.puncture_geometry[1].entry);
  std::vector<double> expected;
  for (const assess::PunctureGeometry& p : session.trace.puncture_geometry) {
    // The direction is read at the end of the tick the puncture was made in.
    const std::size_t k = static_cast<std::size_t>(std::lower_bound(right.time.begin(), right.time.end(), p.time + 0.5e-3) - right.time.begin());
    ASSERT_LT(k, right.size());
    const Eigen::Vector3d tangent = tool_frame(right.trocar_direction[k], right.roll[k]) * start.transpose() * tangent0;
    const Eigen::Vector3d normal(p.normal[0], p.normal[1], p.normal[2]);
    expected.push_back(std::acos(std::min(1.0, std::abs(tangent.dot(normal)))) * 180 / M_PI);
    EXPECT_NEAR(assess::needle_angle_from_perpendicular_deg(p), expected.back(), 3.0) << p.time;
  }
  EXPECT_NEAR(*a.metrics.value("puncture.entry_angle_mean"), expected[0], 3.0);
  EXPECT_NEAR(*a.metrics.value("puncture.exit_angle_max"), expected[1], 3.0);
  EXPECT_GT(*a.metrics.value("puncture.entry_angle_mean"), 20.0);  // the script's limitation, measured
  EXPECT_EQ(*a.metrics.value("needle.drops"), 0.0);
}

TEST(Session, OnSubstepSeesEverySubstepBeforeTheTicksOnTickAndChangesNothing) {
  // The knot-tying scene (environment, self-contact, adaptive sub-steps) for half a second: the
  // sub-steps reported between two on_tick calls are the ones the simulator took in that tick, the
  // last of them is the tick's state, and the session ends on the same bits as without on_substep.
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/knot-tying.json";
  spec.devices = {"scripted:" + kRoot + "/data/trajectories/knot-tying-hold-left.json",
                  "scripted:" + kRoot + "/data/trajectories/knot-tying-hold-right.json"};
  spec.max_duration = 0.5;
  const training::SessionResult plain = training::run_session(spec);
  long calls = 0, accounted = 0, ticks = 0, mismatched_ticks = 0;
  std::vector<physics::Vec3> last_seen;
  spec.on_substep = [&](const physics::ThreadState& s) {
    ++calls;
    last_seen = s.position;
  };
  spec.on_tick = [&](const engine::RealtimeLoop& loop) {
    ++ticks;
    const long taken = loop.simulator().profile().substeps;  // cumulative, no faults here
    const auto& x = loop.state().position;
    const bool same = last_seen.size() == x.size() && std::equal(x.begin(), x.end(), last_seen.begin());
    if (calls != taken || !same) ++mismatched_ticks;
    accounted = taken;
  };
  const training::SessionResult watched = training::run_session(spec);
  EXPECT_EQ(watched.stats.physics_faults, 0u);
  EXPECT_EQ(ticks, 500);
  EXPECT_EQ(mismatched_ticks, 0);
  EXPECT_EQ(calls, accounted);
  EXPECT_GE(calls, ticks);  // at least one sub-step per tick
  EXPECT_EQ(watched.state_hash, plain.state_hash);
}

namespace {

// A session recording as run_session writes its custom events (scene, final state hash), with
// instruments of the given names and `ticks` ticks at 1 kHz.
std::string crafted_recording(const std::string& name, const std::string& state_hash, const std::string& instrument_name,
                              int ticks) {
  const std::string path = (std::filesystem::temp_directory_path() / ("lapknot-crafted-" + name + ".lkrec")).string();
  hw::RecordingHeader header;
  header.instruments = {{instrument_name, "none", hw::DeviceLimits{}}, {instrument_name, "none", hw::DeviceLimits{}}};
  hw::RecordingWriter writer(path, header);
  writer.write_event({0, hw::EventKind::custom, hw::kNoInstrument, 1, std::string(LAPKNOT_SOURCE_DIR) + "/data/scenes/thread-handling.json"});
  for (int k = 0; k < ticks; ++k) {
    const hw::DeviceSample samples[2] = {};
    const hw::ReadStatus statuses[2] = {hw::ReadStatus::ok, hw::ReadStatus::ok};
    const hw::ForceCommand forces[2] = {};
    writer.write_tick(static_cast<std::uint64_t>(k), samples, statuses, forces);
  }
  writer.write_event({static_cast<std::uint64_t>(ticks), hw::EventKind::custom, hw::kNoInstrument, 3, state_hash});
  writer.close();
  return path;
}

}  // namespace

TEST(Replay, AStateHashThatIsNotHexadecimalIsBadInputNamingTheField) {
  // Issue 28.9: it was an internal error (std::stoull threw).
  const std::string path = crafted_recording("bad-hash", "not-a-hash", "left", 10);
  try {
    training::recording_info(path);
    ADD_FAILURE() << "a non-hexadecimal state hash was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("events: final state hash"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  const std::string good = crafted_recording("good-hash", "00000000deadbeef", "left", 10);
  EXPECT_EQ(training::recording_info(good).final_state_hash, 0xdeadbeefull);
  std::filesystem::remove(good);
}

TEST(Replay, InstrumentsNamedNoneAreReplayedForTheRecordedTimeNotTheDefault600Seconds) {
  // Issue 28.9: with no device to replay, the session ran until the default 600 s.
  const std::string path = crafted_recording("none", "0000000000000000", "none", 200);
  const training::SessionSpec spec = training::replay_spec(path);
  EXPECT_TRUE(spec.devices[0].empty());
  EXPECT_LE(spec.max_duration, 0.2 + 1.0 + 1e-9);
  std::filesystem::remove(path);
}

TEST(Breakage, ASuturePulledPastItsBreakingLoadPartsAndTheAttemptFailsSayingWhereAndHow) {
  // 15 cm of 3-0 nylon pinned at one end; the left grasper takes the other end and draws it 25 cm
  // away along the thread in 2 s: far past its breaking extension (5 cm, plus the coupling's
  // stretch at 31 N: 10 cm). The thread parts in the physics; the session goes on to the
  // script's end with no fault, the grasper still holding its piece; the attempt fails with the
  // physics' own record of the tear first among its reasons.
  const auto dir = std::filesystem::temp_directory_path() / ("lapknot-breakage-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string scene = (dir / "pinned.json").string(), pull = (dir / "pull.json").string();
  std::ofstream(scene) << R"({"version": 1, "name": "pinned end",
    "thread": {"material": {"preset": "nylon-3-0", "length": 0.15, "nodes": 60}},
    "shape": {"straight": {"start": [0.07, 0, 0], "direction": [-1, 0, 0]}},
    "integrator": {"method": "implicit-euler", "dt": 0.001}, "duration": 3,
    "controls": [{"node": 0, "kind": "pinned"}]})";
  // The left trocar (the scene's default mount) stands above the free end; the jaws' middle, half
  // a jaw length past the tip, is on the end node when they close.
  std::ofstream(pull) << R"({"pivot": [-0.08, 0, 0.12], "keyframes": [
    {"t": 0.0, "tip": [-0.08, 0, 0.0075], "jaw": 1.0},
    {"t": 0.02, "tip": [-0.08, 0, 0.0075], "jaw": 0.0},
    {"t": 2.02, "tip": [-0.32324, 0, 0.00325], "jaw": 0.0},
    {"t": 2.5, "tip": [-0.32324, 0, 0.00325], "jaw": 0.0}]})";
  training::SessionSpec spec;
  spec.scene_path = scene;
  spec.devices = {"scripted:" + pull, ""};
  spec.max_duration = 3;
  training::SessionResult session = training::run_session(spec);
  std::filesystem::remove_all(dir);

  const auto tear = std::find_if(session.events.begin(), session.events.end(),
                                 [](const engine::LoopEvent& e) { return e.kind == hw::EventKind::breakage; });
  ASSERT_NE(tear, session.events.end()) << "the suture never parted";
  EXPECT_EQ(std::count_if(session.events.begin(), session.events.end(),
                          [](const engine::LoopEvent& e) { return e.kind == hw::EventKind::breakage; }),
            1);
  EXPECT_EQ(tear->text.rfind("suture broken at ", 0), 0u) << tear->text;
  EXPECT_NE(tear->text.find(", link " + std::to_string(tear->code) + ", tension 31."), std::string::npos) << tear->text;
  EXPECT_GT(tear->t, 0.5);  // not before the thread was taut
  EXPECT_LT(tear->t, 2.02);
  ASSERT_EQ(session.final_state.parted, std::vector<int>{static_cast<int>(tear->code)});
  EXPECT_EQ(session.stats.physics_faults, 0u);
  EXPECT_EQ(session.stats.stopped_because, "devices ended");
  // The grasper still holds the end node, which left with its piece: drawn with the hand, far past
  // where the whole thread could reach (15 cm, 20 cm at the breaking strain).
  const int last = session.scene.model.node_count - 1;
  EXPECT_LT(session.final_state.position[last].x(), 0.07 - 0.35);
  // The pinned piece hangs from its pin (its free end fell back from where the tear left it).
  EXPECT_GT(session.final_state.position[tear->code].x(), 0.07 - 0.15);

  const curriculum::Exercise& exercise = *fls().find("thread-handling");
  const training::Assessment a = training::assess_session(session, exercise, nullptr);
  EXPECT_EQ(*a.metrics.value("thread.breakage"), 1.0);
  EXPECT_TRUE(a.score.zeroed);
  EXPECT_FALSE(a.score.passed);
  ASSERT_FALSE(a.score.reasons.empty());
  EXPECT_EQ(a.score.reasons.front(), tear->text);
}

TEST(Session, TheCrossingTrackerIsCheckedAgainstTheClassifierAtEveryFrame) {
  // Issue 23.3: the tracker runs every tick; each frame's classification checks it.
  const training::SessionResult r = attempt("knot-tying.json", "knot-tying-hold-left.json", "knot-tying-draw-right.json");
  const training::KnotOutcome& knot = r.knot;
  EXPECT_GE(knot.tracker_checks, static_cast<int>(0.9 * static_cast<double>(r.frames.size())));
  EXPECT_LE(knot.tracker_disagreements, knot.tracker_checks / 100) << ::testing::PrintToString(knot.tracker_notes);
  EXPECT_EQ(knot.tracker_disagreements == 0, knot.tracker_notes.empty());
}

// Issue 26.1: a signal (here stored by on_tick at 0.3 s, as a handler would) ends the session at
// the next tick boundary, as one the trainee ended; the recording is closed with that end, replays
// to the same state bit for bit and says how it ended; the attempt is scored as incomplete.
TEST(Session, ASignalEndsTheSessionAtATickBoundaryAndTheRecordingReplaysBitForBit) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("lapknot-test-" + std::to_string(::getpid()) + "-signal.lkrec")).string();
  std::atomic<int> signal{0};
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/thread-handling.json";
  spec.devices = {"scripted:" + kRoot + "/data/trajectories/thread-handling-expert-left.json",
                  "scripted:" + kRoot + "/data/trajectories/thread-handling-expert-right.json"};
  spec.record_path = path;
  spec.stop_signal = &signal;
  spec.on_tick = [&](const engine::RealtimeLoop& loop) {
    if (loop.tick_count() == 300) signal = SIGINT;
  };
  training::SessionResult live = training::run_session(spec);
  EXPECT_EQ(live.stats.ticks, 300u);
  EXPECT_EQ(live.stats.stopped_because, "SIGINT");
  EXPECT_EQ(live.ended_early, "ended by the trainee (SIGINT) at 0.300 s");

  const training::RecordingInfo info = training::recording_info(path);
  EXPECT_TRUE(info.complete);
  EXPECT_EQ(info.tick_records, 300u);
  EXPECT_EQ(info.ended_early, live.ended_early);
  training::SessionResult replayed = training::run_session(training::replay_spec(path));
  std::filesystem::remove(path);
  EXPECT_EQ(replayed.stats.ticks, 300u);
  EXPECT_EQ(replayed.state_hash, live.state_hash);
  ASSERT_TRUE(info.final_state_hash);
  EXPECT_EQ(*info.final_state_hash, replayed.state_hash);
  EXPECT_EQ(replayed.ended_early, live.ended_early);

  const training::Assessment a = training::assess_session(replayed, *fls().find("thread-handling"), nullptr);
  EXPECT_FALSE(a.score.passed);
  EXPECT_EQ(a.score.score, 0.0);
  EXPECT_FALSE(a.score.complete);
  ASSERT_FALSE(a.score.reasons.empty());
  EXPECT_EQ(a.score.reasons.front(), "ended by the trainee (SIGINT) at 0.300 s: the attempt is incomplete");
}

// Issue 26.1: a session ends on its own when the exercise's goal is met.
namespace {
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSessionSanitizerBuild = true;
#else
constexpr bool kSessionSanitizerBuild = false;
#endif

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("lapknot-test-" + std::to_string(::getpid()) + "-" + name)).string();
}

// A scripted tie's trajectory with its jaws opened 0.3 s after its last keyframe and held open for
// 1.7 s more: a tie that lets go of the thread, as a trainee does once the knot is down.
std::string released_trajectory(const std::string& name) {
  std::ifstream in(kRoot + "/data/trajectories/" + name);
  nlohmann::json doc = nlohmann::json::parse(in);
  nlohmann::json last = doc["keyframes"].back();
  nlohmann::json open = last;
  open["t"] = last["t"].get<double>() + 0.3;
  open["jaw"] = 1.0;
  nlohmann::json held = open;
  held["t"] = last["t"].get<double>() + 2.0;
  doc["keyframes"].push_back(open);
  doc["keyframes"].push_back(held);
  const std::string path = temp_path("released-" + name);
  std::ofstream(path) << doc.dump();
  return path;
}

// Records a session, replays its recording and checks that the replay ends at the same tick in the
// same state, reporting the recorded ending. Returns the live run.
training::SessionResult record_and_replay(training::SessionSpec spec, const std::string& name) {
  spec.record_path = temp_path(name);
  training::SessionResult live = training::run_session(spec);
  const training::RecordingInfo info = training::recording_info(spec.record_path);
  training::SessionResult replayed = training::run_session(training::replay_spec(spec.record_path));
  std::filesystem::remove(spec.record_path);
  EXPECT_TRUE(info.complete);
  EXPECT_EQ(info.end_reason, live.end_reason);
  EXPECT_EQ(replayed.end_reason, live.end_reason);
  EXPECT_EQ(replayed.ended_early, live.ended_early);
  EXPECT_EQ(replayed.stats.ticks, live.stats.ticks);
  EXPECT_EQ(replayed.state_hash, live.state_hash);
  EXPECT_TRUE(info.final_state_hash && *info.final_state_hash == replayed.state_hash);  // `replay` says MATCHES
  return live;
}
}  // namespace

TEST(Goal, AnExercisesGoalIsItsRequiredKnotOrTheHandOffsItsRubricAsks) {
  const training::SessionGoal square = training::exercise_goal(*fls().find("square-knot"));
  EXPECT_EQ(square.knot, KnotType::kSquare);
  EXPECT_EQ(square.needle_transfers, 0);
  const training::SessionGoal handoff = training::exercise_goal(*fls().find("needle-handoff"));
  EXPECT_FALSE(handoff.knot);
  EXPECT_EQ(handoff.needle_transfers, 2);
  EXPECT_EQ(handoff.needle_holder, 1);  // right.holds_needle_at_end == 1
  EXPECT_EQ(handoff.describe(), "needle handed over 2 times, held by the right alone for 0.5 s");
  EXPECT_FALSE(training::exercise_goal(*fls().find("thread-handling")).active());
}

TEST(Goal, TheKnotGoalWantsTheKnotAndBothHandsOffTheThreadForTheSettleTime) {
  training::SessionGoal goal;
  goal.knot = KnotType::kSquare;
  training::GoalWatch watch(goal);
  const std::array<bool, 2> none{false, false}, left_holds{true, false};
  watch.observe_knot(1.0, KnotType::kGranny);
  watch.observe_tick(1.0, none, none);
  watch.observe_tick(2.0, none, none);
  EXPECT_FALSE(watch.met());  // a granny, however long released
  watch.observe_knot(2.0, KnotType::kSquare);
  watch.observe_tick(2.4, none, none);
  EXPECT_FALSE(watch.met());  // 0.4 s of the square
  watch.observe_tick(2.45, left_holds, none);  // taken up again: the settle starts over
  watch.observe_tick(2.6, none, none);
  watch.observe_tick(3.05, none, none);
  EXPECT_FALSE(watch.met());
  watch.observe_tick(3.1, none, none);
  EXPECT_TRUE(watch.met());
}

TEST(Goal, TheNeedleGoalCountsHandOffsAndWantsTheRequiredHolderAlone) {
  training::SessionGoal goal;
  goal.needle_transfers = 2;
  goal.needle_holder = 1;
  training::GoalWatch watch(goal);
  const std::array<bool, 2> none{false, false}, left{true, false}, both{true, true}, only_right{false, true};
  watch.observe_tick(0.0, none, only_right);  // the scene's own hold: no hand-off
  watch.observe_tick(1.0, none, both);        // both: in the middle of one
  watch.observe_tick(1.1, none, left);
  EXPECT_EQ(watch.needle_transfers(), 1);
  watch.observe_tick(5.0, none, left);
  EXPECT_FALSE(watch.met());  // one hand-off, however long held
  watch.observe_tick(5.1, none, only_right);
  EXPECT_EQ(watch.needle_transfers(), 2);
  watch.observe_tick(5.5, none, only_right);
  EXPECT_FALSE(watch.met());
  watch.observe_tick(5.6, none, only_right);
  EXPECT_TRUE(watch.met());
}

TEST(Goal, TheHandOffEndsOnceHandedBackAndReplaysBitForBitSayingGoalMet) {
  const curriculum::Exercise& exercise = *fls().find("needle-handoff");
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/needle-handoff.json";
  spec.devices = {"scripted:" + kRoot + "/data/trajectories/needle-handoff-expert-left.json",
                  "scripted:" + kRoot + "/data/trajectories/needle-handoff-expert-right.json"};
  spec.goal = training::exercise_goal(exercise);
  training::SessionResult live = record_and_replay(spec, "goal-handoff.lkrec");
  EXPECT_EQ(live.end_reason, "goal met");
  EXPECT_EQ(live.stats.stopped_because, "goal met");
  EXPECT_TRUE(live.ended_early.empty());  // a complete attempt
  EXPECT_LT(live.stats.ticks, expert_handoff().stats.ticks);  // before the script's own end
  EXPECT_EQ(live.goal_text, "needle handed over 2 times, held by the right alone for 0.5 s (met at 4.193 s)");
  const training::Assessment a = training::assess_session(live, exercise);
  EXPECT_TRUE(a.score.passed) << assess::to_json_text(a.score);
}

TEST(Goal, AKnotTiedAndLetGoEndsTheSessionAndReplaysBitForBit) {
  if (kSessionSanitizerBuild) GTEST_SKIP() << "a whole tie: run in the Release build";
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/instrument-tie.json";
  spec.devices = {"scripted:" + released_trajectory("tie-single-left.json"), "scripted:" + released_trajectory("tie-single-right.json")};
  spec.goal.knot = KnotType::kOverhand;
  training::SessionResult live = record_and_replay(spec, "goal-knot.lkrec");
  for (const char* side : {"left", "right"}) std::filesystem::remove(temp_path(std::string("released-tie-single-") + side + ".json"));
  EXPECT_EQ(live.end_reason, "goal met");
  EXPECT_EQ(to_string(live.knot.final.type), "overhand");
  // The jaws open at 6.5 s; the thread is let go within a few ms, and the session ends 0.5 s later
  // (the script runs to 8.2 s).
  EXPECT_GT(live.stats.ticks, 7000u - 1000u);
  EXPECT_LT(live.stats.ticks, 7200u);
}

TEST(Goal, WithoutAGoalAScriptedSessionRunsAsItsScriptDoes) {
  const training::SessionResult r = expert_handoff();
  EXPECT_EQ(r.end_reason, "devices ended");
  EXPECT_TRUE(r.goal_text.empty());
}

// Issue 26.1: the end-of-attempt button (a device button; a scripted keyframe's "buttons": 8;
// OpenIGTLink STRING "end=1", tests/hw/igtl_peer) ends the session at the tick boundary after the
// sample that has it, as one the trainee ended; the recording replays bit for bit and says so.
TEST(Session, AnEndButtonEndsTheSessionAsTheTraineesAndReplaysBitForBit) {
  std::ifstream in(kRoot + "/data/trajectories/thread-handling-expert-right.json");
  nlohmann::json doc = nlohmann::json::parse(in);
  nlohmann::json* pressed = nullptr;
  for (auto& k : doc["keyframes"]) {
    if (k["t"].get<double>() >= 0.5) {
      pressed = &k;
      break;
    }
  }
  ASSERT_NE(pressed, nullptr);
  (*pressed)["buttons"] = hw::kEndAttemptButton;
  const double pressed_at = (*pressed)["t"].get<double>();
  const std::string script = temp_path("end-button-right.json");
  std::ofstream(script) << doc.dump();
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/thread-handling.json";
  spec.devices = {"scripted:" + kRoot + "/data/trajectories/thread-handling-expert-left.json", "scripted:" + script};
  training::SessionResult live = record_and_replay(spec, "end-button.lkrec");
  std::filesystem::remove(script);
  EXPECT_EQ(live.end_reason, "end button");
  // Tick k reads the samples at k * dt: the tick that reads the keyframe's time is the last.
  const auto ticks = static_cast<std::uint64_t>(std::llround(pressed_at / 1e-3)) + 1;
  EXPECT_EQ(live.stats.ticks, ticks);
  char expected[96];
  std::snprintf(expected, sizeof expected, "ended by the trainee (end button, right) at %.3f s", static_cast<double>(ticks) * 1e-3);
  EXPECT_EQ(live.ended_early, expected);
}

// The live window's end key (EndRequest::key, set from the window's thread) ends the session as a
// signal does, and the recording replays to the same state, saying "key".
TEST(Session, AnEndKeyFromTheWindowEndsTheSessionAndReplaysBitForBit) {
  std::atomic<int> request{0};
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/thread-handling.json";
  spec.devices = {"scripted:" + kRoot + "/data/trajectories/thread-handling-expert-left.json",
                  "scripted:" + kRoot + "/data/trajectories/thread-handling-expert-right.json"};
  spec.end_request = &request;
  spec.on_tick = [&](const engine::RealtimeLoop& loop) {
    if (loop.tick_count() == 250) request = static_cast<int>(training::EndRequest::key);
  };
  training::SessionResult live = record_and_replay(spec, "end-key.lkrec");
  EXPECT_EQ(live.stats.ticks, 250u);
  EXPECT_EQ(live.end_reason, "key");
  EXPECT_EQ(live.ended_early, "ended by the trainee (key) at 0.250 s");
}

// A one-handed session (the needle pass: no left device) replays as it ran: the instrument with no
// device stays out of the way in the replay too. Before, the replay gave it its empty recorded
// stream, which put it at a default pose in the tissue: a physics blow-up at the first tick, the
// fault limit at 0.05 s, and `replay` said DIFFERS.
TEST(Replay, AnInstrumentThatHadNoDeviceHasNoneInTheReplay) {
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/needle-pass.json";
  spec.devices = {"", "scripted:" + kRoot + "/data/trajectories/needle-pass-expert-right.json"};
  spec.max_duration = 0.5;
  const training::SessionResult live = record_and_replay(spec, "one-handed.lkrec");
  EXPECT_EQ(live.stats.ticks, 500u);
  EXPECT_EQ(live.stats.physics_faults, 0u);
}
