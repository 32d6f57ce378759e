// Instrument ties in the full simulation (issue 9), end to end from the scene and trajectory files
// written by tools/make_ties.py: instruments with jaws, thread-instrument contact and friction,
// grasping, the thread through a tissue bite (its nodes pinned). For each scripted knot: the type
// the classifier gives the final state, the throws the tracker saw during the attempt, no link
// passing through another at any physics step, no fault, no breakage, and the knot-security pull
// runs on the knot.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <unistd.h>

#include "lapknot/physics/environment.hpp"
#include "lapknot/training/attempt.hpp"
#include "../physics/crossing_check.hpp"

using namespace lapknot;

namespace {
const std::string kRoot = LAPKNOT_SOURCE_DIR;
const std::string kLongScene = kRoot + "/data/scenes/instrument-tie-long.json";

std::array<std::string, 2> tie_devices(const std::string& knot) {
  return {"scripted:" + kRoot + "/data/trajectories/tie-" + knot + "-left.json",
          "scripted:" + kRoot + "/data/trajectories/tie-" + knot + "-right.json"};
}

// Winding angle (rad) of the thread about the line (origin, axis), following the nodes from
// `from` to `to`: each link adds its signed turn about the axis, anticlockwise positive.
double winding_about(const std::vector<physics::Vec3>& x, int from, int to, const physics::Vec3& origin, const physics::Vec3& axis) {
  const physics::Vec3 d = axis.normalized();
  const physics::Vec3 e1 = (physics::Vec3::UnitZ() - d * d.z()).normalized();
  const physics::Vec3 e2 = d.cross(e1);
  auto angle = [&](int i) {
    const physics::Vec3 r = x[i] - origin;
    return std::atan2(r.dot(e2), r.dot(e1));
  };
  double total = 0;
  const int step = to > from ? 1 : -1;
  for (int i = from; i != to; i += step) {
    double turn = angle(i + step) - angle(i);
    while (turn > M_PI) turn -= 2 * M_PI;
    while (turn < -M_PI) turn += 2 * M_PI;
    total += turn;
  }
  return total;
}

std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("lapknot-ties-" + std::to_string(::getpid()) + "-" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

struct TieRun {
  training::SessionResult session;
  int pass_throughs = 0;        // physics sub-steps in which two links passed through each other
  double peak_tension = 0;      // N, largest link tension outside the pinned tissue bite
  double max_wrap_turns = 0;    // turns of the long end about the left jaws (signed, largest |.|)
  // Run as an attempt at an exercise: what training::train returned, and the attempts the
  // database then lists for the trainee.
  training::TrainResult trained;
  std::vector<db::Attempt> attempts;
};

// A scripted tie, measured at every physics sub-step and tick. With `exercise` (of
// data/curricula/instrument-ties.json, whose scene must be scene_path) it runs through
// training::train as an attempt by a new trainee in a fresh database, so that one session gives
// both the physics checks and the stored attempt.
TieRun run_tie(const std::string& knot, const std::string& scene_path = kRoot + "/data/scenes/instrument-tie.json",
               double max_duration = 600, const std::string& exercise = "") {
  const engine::Scene scene = engine::load_scene(scene_path);
  std::set<int> pinned;
  for (const auto& c : scene.controls) pinned.insert(c.node);
  const int hole = *pinned.begin();  // the long end (node 0 side) leaves the bite here
  TieRun run;
  // Each accepted sub-step against the one before it: a tick may take up to 64 adaptive sub-steps
  // (a released tail springing back), and a straight line between whole ticks then crosses links
  // that no sub-step passed through.
  std::vector<physics::Vec3> previous = scene.initial.position;
  const auto on_substep = [&](const physics::ThreadState& s) {
    if (physics::testing::find_pass_through(previous, s.position).found()) ++run.pass_throughs;
    previous = s.position;
  };
  const auto on_tick = [&](const engine::RealtimeLoop& loop) {
    const auto& x = loop.state().position;
    const auto& model = loop.simulator().model();
    // From the second tick: the long-end scene starts with its end link 1% stretched (7 N; its shape
    // polyline is coarser than the node spacing at the corner), which the first tick relaxes.
    for (int a = 0; a + 1 < model.node_count && loop.tick_count() > 1; ++a) {
      if (pinned.count(a) && pinned.count(a + 1)) continue;  // the bite is held where it was laid
      const double strain = (x[a + 1] - x[a]).norm() / model.link_rest_length[a] - 1;
      const double tension = strain * model.stretch_stiffness[a] * model.link_rest_length[a];
      run.peak_tension = std::max(run.peak_tension, tension);
    }
    const int held = loop.held_node(1);
    if (held >= 0 && loop.tick_count() % 10 == 0) {
      const auto& left = loop.environment()->instrument(0);
      const double turns = winding_about(x, hole, held, left.tip(), left.direction()) / (2 * M_PI);
      if (std::abs(turns) > std::abs(run.max_wrap_turns)) run.max_wrap_turns = turns;
    }
  };
  if (exercise.empty()) {
    training::SessionSpec spec;
    spec.scene_path = scene_path;
    spec.max_duration = max_duration;
    spec.devices = tie_devices(knot);
    spec.on_substep = on_substep;
    spec.on_tick = on_tick;
    run.session = training::run_session(spec);
    return run;
  }
  const std::string dir = temp_dir("train-" + knot);
  const curriculum::Curriculum ties = curriculum::load_curriculum(kRoot + "/data/curricula/instrument-ties.json");
  EXPECT_TRUE(std::filesystem::equivalent(ties.find(exercise)->scene_path, scene_path)) << exercise;
  {
    db::Database database = db::Database::open(dir + "/t.db");
    const db::Trainee trainee = database.add_trainee({"Scripted " + knot, "ties", std::nullopt});
    training::TrainOptions options;
    options.devices = tie_devices(knot);
    options.recordings_dir = dir + "/recordings";
    options.exercise_id = exercise;
    options.on_substep = on_substep;
    options.on_tick = on_tick;
    run.trained = training::train(database, ties, trainee, options);
    run.session = std::move(run.trained.session);
    db::AttemptFilter filter;
    filter.trainee_id = trainee.id;
    run.attempts = database.list_attempts(filter);
  }
  std::filesystem::remove_all(dir);
  return run;
}

// tension_limit: fraction of the thread's breaking load (31 N for 3-0 nylon) the peak must stay under.
void expect_physically_sound(const TieRun& run, double tension_limit) {
  EXPECT_EQ(run.pass_throughs, 0);
  EXPECT_EQ(run.session.stats.physics_faults, 0u);
  for (const auto& e : run.session.events) EXPECT_NE(e.kind, hw::EventKind::breakage) << e.text;
  EXPECT_LT(run.peak_tension, tension_limit * run.session.scene.model.breaking_load);
}

// The expert single throw as an attempt at tie-single-throw, run once per test process: the three
// tests that look at it are one ctest test (tests/training/CMakeLists.txt, TOGETHER), so it is tied
// once. Its session is the plain session's bit for bit (`lapknot train` and `lapknot run` with the
// same scripts end in the same final state hash, 48ebcc07dfe4235c), so the tests of the tie itself
// read it too.
const TieRun& expert_single() {
  static const TieRun run = run_tie("single", kRoot + "/data/scenes/instrument-tie.json", 600, "tie-single-throw");
  return run;
}

// The expert square knot on the long-end scene as an attempt at tie-square-knot, the same way (the
// trained and the plain sessions end in 5bd813436a29bacd): the stored attempt's test and the
// novice's comparison read it.
const TieRun& expert_square() {
  static const TieRun run = run_tie("square", kLongScene, 600, "tie-square-knot");
  return run;
}

// Under AddressSanitizer a tie session runs 20-40 times slower (135 s for the expert's 3.5 s);
// the sanitizer build can run the expert tie through every code path these tests reach (ctest -L
// long-physics; make test-asan leaves it out, tests/training/CMakeLists.txt says what covers its
// code there) and leaves the further whole sessions (the novice's 10 s, the stored attempt) to the
// Release build, as the CLI tests do (tests/apps/CMakeLists.txt).
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizerBuild = true;
#else
constexpr bool kSanitizerBuild = false;
#endif

}  // namespace

TEST(InstrumentTie, SingleThrowIsAnOverhandTiedRoundTheLeftJaws) {
  const TieRun& run = expert_single();
  // Measured peak 9.2 N, while the wrap slides off the left jaw tips over the tail.
  expect_physically_sound(run, 0.5);
  // The C-loop: the long end went more than once round the left jaws, anticlockwise as scripted.
  EXPECT_GT(run.max_wrap_turns, 1.0);
  // One grasp per hand: the right takes the long end (scripted node 3: the node nearest the jaws'
  // middle is taken, one link either way), the left the tail.
  int grasps[2] = {0, 0};
  for (const auto& e : run.session.events) {
    if (e.kind != hw::EventKind::grasp) continue;
    ++grasps[e.instrument];
    if (e.instrument == 1) {
      EXPECT_NEAR(static_cast<int>(e.code), 3, 1);
      EXPECT_LT(e.t, 0.15);  // while its jaws close (0 .. 0.15 s)
    }
  }
  EXPECT_EQ(grasps[0], 1);
  EXPECT_EQ(grasps[1], 1);
  const auto& knot = run.session.knot;
  EXPECT_EQ(to_string(knot.final.type), "overhand");
  ASSERT_EQ(knot.throws.size(), 1u);
  EXPECT_EQ(knot.throws[0].wraps, 1);
  // Sense +1 in the script (anticlockwise about the left jaws' axis) gives positive crossings here.
  EXPECT_EQ(to_string(knot.throws[0].sense), "right");
  // The scored throw is the crossing tracker's (issue 23): followed, formed within two of the
  // classifier's 10 ms frames of the throw's time, wrapped round the left (the instrument that
  // holds the tail on the throw's shorter side; the right's orbit made the wrap).
  EXPECT_TRUE(knot.throws[0].tracked);
  EXPECT_NEAR(knot.throws[0].formed_at, knot.throws[0].time, 0.02);
  EXPECT_EQ(knot.throws[0].instrument, 0);
  EXPECT_EQ(knot.tracker_disagreements, 0);
  // Loaded as the wound loads it (training/security.hpp), a single throw does not hold: its ears
  // run through it.
  const auto security = training::knot_security(run.session.scene, run.session.final_state);
  EXPECT_TRUE(security.bite_found);
  EXPECT_TRUE(security.completed);
  EXPECT_FALSE(security.broke);
  EXPECT_FALSE(security.held);
  EXPECT_GT(security.slip, 0.001);
}

TEST(InstrumentTie, TrainingStoresTheScriptedSingleThrowAsAnOverhandAttempt) {
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  const TieRun& stored = expert_single();
  const auto& r = stored.trained;
  EXPECT_EQ(to_string(r.knot_type), "overhand");
  ASSERT_TRUE(r.assessment.security);
  // A single throw does not hold under the wound's pull (training/security.hpp), and the stored
  // attempt is the tie as tied.
  EXPECT_FALSE(r.assessment.security->held);
  const auto& attempts = stored.attempts;
  ASSERT_EQ(attempts.size(), 1u);
  EXPECT_EQ(to_string(attempts[0].record.knot_type), "overhand");
  ASSERT_EQ(attempts[0].record.throw_sequence.size(), 1u);
  EXPECT_EQ(attempts[0].record.throw_sequence[0]["wraps"], 1);
  EXPECT_EQ(attempts[0].record.throw_sequence[0]["sense"], "right");
}

TEST(InstrumentTie, NoviceSingleThrowIsSlowerWithMoreMotionAndForce) {
  const curriculum::Curriculum ties = curriculum::load_curriculum(kRoot + "/data/curricula/instrument-ties.json");
  const curriculum::Exercise& exercise = *ties.find("tie-single-throw");
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  TieRun expert = expert_single();  // a copy: assess_session fills in its trace
  TieRun novice = run_tie("single-novice");
  // The novice pulls harder (measured peak 26.6 N against the expert's 9.2 N), still short of breaking it.
  expect_physically_sound(novice, 1.0);
  EXPECT_GT(novice.peak_tension, expert.peak_tension);
  EXPECT_EQ(to_string(novice.session.knot.final.type), "overhand");
  ASSERT_EQ(novice.session.knot.throws.size(), 1u);
  EXPECT_EQ(to_string(novice.session.knot.throws[0].sense), "right");
  const auto a = training::assess_session(expert.session, exercise);
  const auto b = training::assess_session(novice.session, exercise, &expert.session.trace);
  // Scripted 1.5 times slower plus the wandering; measured 4.4 s against 8.7 s, and 165 against
  // 228 (total.path_length) of instrument motion.
  EXPECT_GT(*b.metrics.value("time"), 1.5 * *a.metrics.value("time"));
  EXPECT_GT(*b.metrics.value("total.path_length"), 1.2 * *a.metrics.value("total.path_length"));
  EXPECT_LT(b.score.score, a.score.score);
}

TEST(InstrumentTie, SelfFrictionHoldsTheLaidDownFirstThrowOnceTheTailIsLetGo) {
  // The square knot's first 8.1 s: its first throw laid down, then the left lets the tail go
  // (6.53 s) and backs off, and both hold still. With the scene's nylon-on-nylon friction (0.2)
  // the throw holds; without it, it springs open (measured: unknot from 7.8 s).
  if (kSanitizerBuild) GTEST_SKIP() << "two whole sessions: run in the Release build";
  const std::string dir = temp_dir("friction");
  std::ifstream in(kLongScene);
  nlohmann::json scene = nlohmann::json::parse(in);
  ASSERT_EQ(scene["thread"]["material"]["self_friction"], 0.2);
  scene["thread"]["material"]["self_friction"] = 0.0;
  const std::string frictionless = dir + "/frictionless.json";
  std::ofstream(frictionless) << scene.dump();
  const TieRun with = run_tie("square", kLongScene, 8.1);
  const TieRun without = run_tie("square", frictionless, 8.1);
  for (const TieRun* run : {&with, &without}) {
    bool released = false;
    for (const auto& e : run->session.events) released = released || (e.kind == hw::EventKind::release && e.instrument == 0);
    EXPECT_TRUE(released);  // the left let the tail go
    expect_physically_sound(*run, 0.5);
  }
  EXPECT_EQ(to_string(with.session.knot.final.type), "overhand");
  EXPECT_EQ(to_string(without.session.knot.final.type), "unknot");
  std::filesystem::remove_all(dir);
}

// One throw as the script ties it: its wraps round the left jaws and its sense.
struct ScriptedThrow {
  int wraps;
  std::string sense;
};

// A knot of several throws on the long-end scene (tools/make_ties.py: each later throw taken with
// the tail where the simulation put it): sound (the peak under tension_limit of the breaking load),
// the classified type, the tracker's throws as scripted (each alternating when its sense differs
// from the one before), one grasp of the tail per throw, and the knot-security pull.
void expect_tied_as_scripted(const TieRun& run, const std::string& type, const std::vector<ScriptedThrow>& script,
                             double tension_limit = 0.5) {
  expect_physically_sound(run, tension_limit);
  const auto& knot = run.session.knot;
  EXPECT_EQ(to_string(knot.final.type), type);
  ASSERT_EQ(knot.throws.size(), script.size());
  for (std::size_t i = 0; i < script.size(); ++i) {
    SCOPED_TRACE("throw " + std::to_string(i + 1));
    EXPECT_EQ(knot.throws[i].wraps, script[i].wraps);
    EXPECT_EQ(to_string(knot.throws[i].sense), script[i].sense);
    if (i > 0) {
      EXPECT_EQ(knot.throws[i].alternates, script[i].sense != script[i - 1].sense);
    }
  }
  // One grasp of the tail per throw by the left, and the right's one of the long end.
  int grasps[2] = {0, 0};
  for (const auto& e : run.session.events)
    if (e.kind == hw::EventKind::grasp) ++grasps[e.instrument];
  EXPECT_EQ(grasps[0], static_cast<int>(script.size()));
  EXPECT_EQ(grasps[1], 1);
  // The security pull runs on the knot (its order over the knots: tests/ties/test_knot_security.cpp;
  // the FLS knot's pull parts a link, a failure by breakage it reports).
  const auto security = training::knot_security(run.session.scene, run.session.final_state);
  EXPECT_TRUE(security.bite_found);
  EXPECT_TRUE(security.completed);
}

// A tie run as an attempt at an exercise that asks for the knot it ties (`tied`): a passing
// attempt, stored with its `throws` throws. Returns the stored attempt's record.
db::AttemptRecord expect_stored_as_passing(const TieRun& run, const std::string& tied, std::size_t throws) {
  const auto& r = run.trained;
  EXPECT_EQ(to_string(r.knot_type), tied);
  EXPECT_TRUE(r.assessment.score.knot_type_correct);
  EXPECT_FALSE(r.assessment.score.zeroed);
  EXPECT_GT(r.assessment.score.score, 0.0);
  EXPECT_EQ(run.attempts.size(), 1u);
  if (run.attempts.empty()) return {};
  EXPECT_EQ(to_string(run.attempts[0].record.knot_type), tied);
  EXPECT_EQ(run.attempts[0].record.throw_sequence.size(), throws);
  return run.attempts[0].record;
}

// A tie run as an attempt at an exercise that requires `required`, which tied `tied` instead:
// stored, scored 0 with the reason, and the exercise not made proficient. Returns the stored
// attempt's record.
db::AttemptRecord expect_stored_as_failed(const TieRun& run, const std::string& required, const std::string& tied) {
  const auto& r = run.trained;
  EXPECT_EQ(to_string(r.knot_type), tied);
  EXPECT_EQ(r.assessment.score.score, 0.0);
  EXPECT_TRUE(r.assessment.score.zeroed);
  EXPECT_FALSE(r.assessment.score.knot_type_correct);
  bool says_why = false;
  for (const auto& reason : r.assessment.score.reasons) says_why = says_why || reason.find(tied + " tied, " + required + " required") != std::string::npos;
  EXPECT_TRUE(says_why);
  EXPECT_NE(r.status, curriculum::ExerciseStatus::proficient);
  EXPECT_EQ(run.attempts.size(), 1u);
  if (run.attempts.empty()) return {};
  EXPECT_EQ(to_string(run.attempts[0].record.knot_type), tied);
  EXPECT_EQ(run.attempts[0].record.score, 0.0);
  return run.attempts[0].record;
}

// Each knot below is one session, run as an attempt at its exercise: the physics checks, the
// classified type and throws, and the stored attempt.

TEST(InstrumentTie, SquareKnotIsTwoThrowsOfOppositeSenseStoredAsAPassingAttempt) {
  // The second wrap goes round the left jaws the other way (1.5 turns: the long end already lies
  // half a turn round them when it starts); the hands do not cross, so the knot is square.
  // Measured peak tension 6.5 N (granny 7.7 N).
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  const TieRun& run = expert_square();
  expect_tied_as_scripted(run, "square", {{1, "right"}, {1, "left"}});
  const db::AttemptRecord record = expect_stored_as_passing(run, "square", 2);
  ASSERT_EQ(record.throw_sequence.size(), 2u);
  EXPECT_EQ(record.throw_sequence[0]["sense"], "right");
  EXPECT_EQ(record.throw_sequence[1]["sense"], "left");
}

TEST(InstrumentTie, GrannyKnotIsTwoThrowsOfTheSameSenseAndFailsTheSquareKnot) {
  // A trainee who ties a granny where the exercise asks for a square knot fails the attempt: it is
  // stored and scored 0 with the reason, not passed or dropped.
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  const TieRun run = run_tie("granny", kLongScene, 600, "tie-square-knot");
  expect_tied_as_scripted(run, "granny", {{1, "right"}, {1, "right"}});
  EXPECT_EQ(expect_stored_as_failed(run, "square", "granny").throw_sequence.size(), 2u);
}

TEST(InstrumentTie, SurgeonsKnotIsADoubleThrowThenASingleOfTheOtherSenseStoredAsAPassingAttempt) {
  // tools/make_ties.py surgeon: the left waits at the tail, jaws closed, while the right winds the
  // long end twice round them near the hinge; the left then takes the tail and backs out, and the
  // double wrap slides off its jaw tips over it (plan_double_first_throw). The second throw is the
  // later throws' plan, wrapped the other way. Measured peak tension 15.2 N (49% of the breaking
  // load), in the two-turn orbit, where the long end is pulled round the jaws.
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  const TieRun run = run_tie("surgeon", kLongScene, 600, "tie-surgeons-knot");
  expect_tied_as_scripted(run, "surgeon", {{2, "right"}, {1, "left"}});
  // The long end went twice round the left jaws in the first throw (the tracker counts the wraps
  // from the crossings; this counts the turns about the jaws while the left held the tail).
  EXPECT_GT(run.max_wrap_turns, 2.0);
  const db::AttemptRecord record = expect_stored_as_passing(run, "surgeon", 2);
  ASSERT_EQ(record.throw_sequence.size(), 2u);
  EXPECT_EQ(record.throw_sequence[0]["wraps"], 2);
  EXPECT_EQ(record.throw_sequence[1]["wraps"], 1);
  EXPECT_EQ(record.throw_sequence[1]["alternates"], true);
}

TEST(InstrumentTie, FlsKnotIsADoubleThrowThenTwoSinglesEachOfTheOtherSenseStoredAsAPassingAttempt) {
  // tools/make_ties.py fls: the surgeon's knot's two throws, then a third of the first throw's
  // sense, planned the same way. Measured peak tension 22.5 N (73% of the breaking load), on the
  // tail beside the left's jaws as it backs out with it in the third throw. The tie-fls-knot
  // exercise asks for the FLS task's knot, which must also hold under the security pull
  // (knot.secure); the scripted tie passes it within the task's 112 s.
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  const TieRun run = run_tie("fls", kLongScene, 600, "tie-fls-knot");
  expect_tied_as_scripted(run, "fls-intracorporeal", {{2, "right"}, {1, "left"}, {1, "right"}}, 0.8);
  const db::AttemptRecord record = expect_stored_as_passing(run, "fls-intracorporeal", 3);
  ASSERT_EQ(record.throw_sequence.size(), 3u);
  EXPECT_EQ(record.throw_sequence[0]["wraps"], 2);
  for (int i : {1, 2}) {
    EXPECT_EQ(record.throw_sequence[i]["wraps"], 1);
    EXPECT_EQ(record.throw_sequence[i]["alternates"], true);
  }
}

TEST(InstrumentTie, NoviceSquareKnotIsSlowerWithMoreMotionAndForce) {
  // The novice's square knot (tools/make_ties.py square-novice): every move 1.5 times slower, the
  // left wandering and the right lifting the long end and hesitating before each wrap, both throws
  // laid down further apart. The same knot, more time, more instrument motion, a higher peak
  // tension and a lower score than the expert's.
  if (kSanitizerBuild) GTEST_SKIP() << "two whole sessions: run in the Release build";
  const curriculum::Curriculum ties = curriculum::load_curriculum(kRoot + "/data/curricula/instrument-ties.json");
  const curriculum::Exercise& exercise = *ties.find("tie-square-knot");
  TieRun expert = expert_square();  // a copy: assess_session fills in its trace
  TieRun novice = run_tie("square-novice", kLongScene);
  expect_tied_as_scripted(novice, "square", {{1, "right"}, {1, "left"}});
  EXPECT_GT(novice.peak_tension, expert.peak_tension);
  const auto a = training::assess_session(expert.session, exercise);
  const auto b = training::assess_session(novice.session, exercise, &expert.session.trace);
  std::printf("expert: time %.2f s, path %.1f, peak %.2f N, score %.1f; novice: %.2f s, %.1f, %.2f N, %.1f\n",
              *a.metrics.value("time"), *a.metrics.value("total.path_length"), expert.peak_tension, a.score.score,
              *b.metrics.value("time"), *b.metrics.value("total.path_length"), novice.peak_tension, b.score.score);
  EXPECT_GT(*b.metrics.value("time"), 1.4 * *a.metrics.value("time"));
  EXPECT_GT(*b.metrics.value("total.path_length"), 1.1 * *a.metrics.value("total.path_length"));
  EXPECT_LT(b.score.score, a.score.score);
}

TEST(InstrumentTie, ATailDroppedInTheSecondThrowIsStoredAsTheFailedAttemptItIs) {
  // tools/make_ties.py square-dropped: the square knot's script, except that the left's jaws slip
  // open as soon as they have the tail in the second throw, so the left backs out without it and
  // the second wrap comes off its jaws empty. Only the first throw is left, and the attempt is
  // stored as the failure it is, not passed or hidden.
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  const TieRun run = run_tie("square-dropped", kLongScene, 600, "tie-square-knot");
  expect_physically_sound(run, 0.5);
  const db::AttemptRecord record = expect_stored_as_failed(run, "square", "overhand");
  ASSERT_EQ(record.throw_sequence.size(), 1u);
  EXPECT_EQ(record.throw_sequence[0]["sense"], "right");
}

TEST(InstrumentTie, ATangledDoubleThrowIsStoredAsTheFailedAttemptItIs) {
  // tools/make_ties.py surgeon-tangled: a double first throw that goes wrong (a smaller circle just
  // behind the left's hinge), and the trainee stops there. The thread ends twisted into a 7_1 knot,
  // none of the surgical knots; stored for the surgeon's knot, the attempt fails and says why.
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  const TieRun run = run_tie("surgeon-tangled", kLongScene, 600, "tie-surgeons-knot");
  expect_physically_sound(run, 1.0);  // a tangle, not a break: measured peak 24.4 N
  EXPECT_EQ(to_string(run.session.knot.final.type), "other");
  EXPECT_TRUE(run.session.knot.throws.empty());
  EXPECT_TRUE(expect_stored_as_failed(run, "surgeon", "other").throw_sequence.empty());
}

TEST(InstrumentTie, TheLongEndSceneLeavesWhatASecondWrapNeedsFree) {
  // What stops a second throw on data/scenes/instrument-tie.json is length: after the first throw
  // about 26 mm of long end and 20 mm of tail are free, and a wrap round the left jaws where they
  // can reach the tail needs about 50 mm of long end (tools/make_ties.py), with the tail reaching
  // past the jaw tips beyond it (docs/ties.md). The long-end scene has 40 mm more long end, bent
  // towards the right trocar, which holds it at its end and lays the throw down 62 mm out, and a
  // 32 mm tail instead of 22 mm. Its scripted single throw ties there, soundly, and leaves more than
  // 50 mm of long end and 25 mm of tail free (measured 65 and 27 mm).
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  const TieRun run = run_tie("single-long", kLongScene);
  expect_physically_sound(run, 0.5);  // measured peak 6.2 N
  const auto& knot = run.session.knot;
  EXPECT_EQ(to_string(knot.final.type), "overhand");
  ASSERT_EQ(knot.throws.size(), 1u);
  EXPECT_EQ(to_string(knot.throws[0].sense), "right");
  // Free ends: from each end to the first node within 2.5 diameters of a part of the thread more
  // than 4 links away along it (where the knot starts).
  const auto& x = run.session.final_state.position;
  const auto& model = run.session.scene.model;
  const int n = static_cast<int>(x.size());
  const auto touches = [&](int i) {
    for (int j = 0; j < n; ++j)
      if (std::abs(i - j) > 4 && (x[i] - x[j]).norm() < 2.5 * model.diameter) return true;
    return false;
  };
  int first = 0, last = n - 1;
  while (first < n && !touches(first)) ++first;
  while (last >= 0 && !touches(last)) --last;
  ASSERT_LT(first, n);  // it does reach a knot
  double long_end = 0, tail = 0;
  for (int a = 0; a < first; ++a) long_end += model.link_rest_length[a];
  for (int a = last; a + 1 < n; ++a) tail += model.link_rest_length[a];
  EXPECT_GT(long_end, 0.050);
  EXPECT_GT(tail, 0.025);
}
