// Attempts end to end: a scripted expert and novice through the loop, their traces, metrics and
// scores; re-scoring a recording under a changed rubric; training with progress in the database;
// knot security by physics; attempt status (invalid when a simulator fault stopped the session).
#include "lapknot/training/attempt.hpp"

#include <gtest/gtest.h>

#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <mutex>
#include <thread>
#include <stdlib.h>
#include <unistd.h>

#include "../hw/full_disk.hpp"
#include "../physics/physics_scenes.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/hw/recording.hpp"

using namespace lapknot;

namespace {
const std::string kRoot = LAPKNOT_SOURCE_DIR;

std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("lapknot-training-" + std::to_string(::getpid()) + "-" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

training::SessionSpec handling(const std::string& level, const std::string& record = "") {
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/thread-handling.json";
  spec.devices[0] = "scripted:" + kRoot + "/data/trajectories/thread-handling-" + level + "-left.json";
  spec.devices[1] = "scripted:" + kRoot + "/data/trajectories/thread-handling-" + level + "-right.json";
  spec.record_path = record;
  return spec;
}

const curriculum::Curriculum& fls() {
  static const curriculum::Curriculum c = curriculum::load_curriculum(kRoot + "/data/curricula/fls-knot-tying.json");
  return c;
}

// Thread handling (the fls curriculum's first exercise, a 6.4 s script), guided along the expert's
// own path: full for one pass, half for one, then unguided; proficient after one unguided pass.
curriculum::Curriculum guided_handling(const std::string& dir) {
  const std::string data = kRoot + "/data";
  const std::string text = R"({"schema_version": 1, "id": "guided-handling", "title": "Guided handling", "modules": [
    {"id": "m", "title": "M", "exercises": [
      {"id": "handling", "title": "Thread handling, guided", "scene": ")" + data + R"(/scenes/thread-handling.json",
       "instruments": {"left": "grasper", "right": "grasper"}, "task": {"start": "first_grasp", "end": "last_event"},
       "rubric": {"version": 1, "cutoff_s": 300, "criteria": [{"metric": "time", "op": "<=", "threshold": 60}]},
       "proficiency": {"consecutive": 1, "additional": 0}, "prerequisites": [], "practice_cap": 10,
       "guidance": {"reference": {"left": ")" + data + R"(/trajectories/thread-handling-expert-left.json",
                                  "right": ")" + data + R"(/trajectories/thread-handling-expert-right.json"},
                    "mode": "nearest_ahead", "stiffness_N_per_m": 200, "damping_Ns_per_m": 2,
                    "stages": [{"level": 1, "passes": 1}, {"level": 0.5, "passes": 1}, {"level": 0}]}}]}]})";
  const std::string file = dir + "/guided.json";
  std::ofstream(file) << text;
  return curriculum::load_curriculum(file);
}

double metric(const nlohmann::json& metrics, const std::string& name) { return metrics.at(name).at("value").get<double>(); }

}  // namespace

// The heaviest whole sessions (two or three 20-30 s attempts each) run in the Release build only,
// as the CLI tests do: their code runs under the sanitizers in the other tests of this file, and
// under ASan these two alone took five minutes of CI.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizerBuild = true;
#else
constexpr bool kSanitizerBuild = false;
#endif

TEST(Training, ExpertAndNoviceAreToldApart) {
  if (kSanitizerBuild) GTEST_SKIP() << "whole sessions: run in the Release build";
  const curriculum::Exercise& exercise = *fls().find("thread-handling");
  auto expert = training::run_session(handling("expert"));
  auto novice = training::run_session(handling("novice"));
  // Both grasp the thread with each hand.
  int expert_grasps = 0, novice_grasps = 0;
  for (const auto& e : expert.trace.events) expert_grasps += e.kind == assess::EventKind::grasp;
  for (const auto& e : novice.trace.events) novice_grasps += e.kind == assess::EventKind::grasp;
  EXPECT_EQ(expert_grasps, 2);
  EXPECT_EQ(novice_grasps, 2);
  const auto a = training::assess_session(expert, exercise);
  const auto b = training::assess_session(novice, exercise, &expert.trace);
  EXPECT_TRUE(a.score.passed);
  EXPECT_FALSE(b.score.passed);  // pulled the thread taut: tension above the rubric's 3 N
  EXPECT_GT(*b.metrics.value("thread.max_tension"), 3.0);
  EXPECT_LT(*a.metrics.value("thread.max_tension"), 1.0);
  EXPECT_GT(*b.metrics.value("time"), 1.5 * *a.metrics.value("time"));
  EXPECT_GT(*b.metrics.value("total.path_length"), *a.metrics.value("total.path_length"));
  EXPECT_GT(a.score.score, b.score.score);
}

TEST(Training, ARecordingIsReScoredUnderAChangedRubricWithoutTheTrainee) {
  if (kSanitizerBuild) GTEST_SKIP() << "whole sessions: run in the Release build";
  const std::string dir = temp_dir("rescore");
  const std::string recording = dir + "/novice.lkrec";
  auto live = training::run_session(handling("novice", recording));
  curriculum::Exercise exercise = *fls().find("thread-handling");
  const auto first = training::assess_session(live, exercise);
  // Replay from the recording alone.
  const auto info = training::recording_info(recording);
  ASSERT_TRUE(info.final_state_hash);
  EXPECT_EQ(*info.final_state_hash, live.state_hash);
  auto again = training::run_session(training::replay_spec(recording));
  EXPECT_EQ(again.state_hash, live.state_hash);
  const auto same = training::assess_session(again, exercise);
  EXPECT_EQ(same.score.score, first.score.score);
  EXPECT_EQ(same.metrics.to_json_text(), first.metrics.to_json_text());
  // A more lenient tension criterion passes the same recorded attempt.
  for (auto& c : exercise.rubric.criteria) {
    if (c.metric == "thread.max_tension") c.threshold = 10;
  }
  EXPECT_FALSE(first.score.passed);
  EXPECT_TRUE(training::assess_session(again, exercise).score.passed);
  std::filesystem::remove_all(dir);
}

// Five identical expert sessions to reach proficiency: 49 s of the sanitizer run for the same code
// path five times. Under the sanitizers train() runs once (ARescoreThatChangesAPassUpdatesProgress)
// and the proficiency rule in the curriculum and db tests; the Release build runs all five.
TEST(Training, TrainStoresAttemptsAndUnlocksTheNextExercise) {
  if (kSanitizerBuild) GTEST_SKIP() << "five whole sessions: run in the Release build";
  const std::string dir = temp_dir("train");
  db::Database database = db::Database::open(dir + "/t.db");
  const db::Trainee trainee = database.add_trainee({"Test Trainee", "c1", std::nullopt});
  training::TrainOptions options;
  options.devices = handling("expert").devices;
  options.recordings_dir = dir + "/recordings";
  // thread-handling: two in a row plus three more = five passes to proficiency.
  std::vector<std::string> unlocked;
  for (int k = 0; k < 5; ++k) {
    const auto r = training::train(database, fls(), trainee, options);
    EXPECT_EQ(r.exercise_id, "thread-handling");
    EXPECT_TRUE(r.assessment.score.passed);
    EXPECT_TRUE(std::filesystem::exists(r.recording_path));
    unlocked = r.unlocked;
    if (k < 4) {
      EXPECT_TRUE(r.unlocked.empty()) << k;
    }
  }
  EXPECT_EQ(unlocked, std::vector<std::string>{"needle-handoff"});
  const auto progress = database.get_progress(trainee.id, "thread-handling");
  ASSERT_TRUE(progress);
  EXPECT_EQ(progress->status, db::ProgressStatus::kProficient);
  EXPECT_EQ(progress->attempts, 5);
  db::AttemptFilter filter;
  filter.trainee_id = trainee.id;
  const auto attempts = database.list_attempts(filter);
  ASSERT_EQ(attempts.size(), 5u);
  EXPECT_TRUE(attempts[0].record.metrics.contains("time"));
  EXPECT_EQ(attempts[0].record.curriculum_hash, fls().content_hash);
  std::filesystem::remove_all(dir);
}

// Issue 28.12: an exercise id is free text in a curriculum; one with a '/' used to make train fail
// (the recording's file name pointed into a folder that does not exist).
TEST(Training, AnExerciseIdWithASlashStillRecordsInTheRecordingsFolder) {
  if (kSanitizerBuild) GTEST_SKIP() << "a whole session: run in the Release build";
  const std::string dir = temp_dir("id-slash");
  db::Database database = db::Database::open(dir + "/t.db");
  const db::Trainee trainee = database.add_trainee({"Test Trainee", "c1", std::nullopt});
  curriculum::Curriculum renamed = fls();
  const std::string id = "module 1/../thread handling";
  for (auto& e : renamed.exercises) {
    if (e.id == "thread-handling") e.id = id;
    for (auto& p : e.prerequisites) {
      if (p == "thread-handling") p = id;
    }
  }
  training::TrainOptions options;
  options.devices = handling("expert").devices;
  options.recordings_dir = dir + "/recordings";
  const auto r = training::train(database, renamed, trainee, options);
  EXPECT_EQ(r.exercise_id, id);
  EXPECT_TRUE(std::filesystem::exists(r.recording_path));
  EXPECT_EQ(std::filesystem::path(r.recording_path).parent_path(), std::filesystem::path(options.recordings_dir));
  db::AttemptFilter filter;
  filter.trainee_id = trainee.id;
  const auto attempts = database.list_attempts(filter);
  ASSERT_EQ(attempts.size(), 1u);
  EXPECT_EQ(attempts[0].record.exercise_id, id);
  std::filesystem::remove_all(dir);
}

// Issue 28.1: three `lapknot train` for one trainee at once, each with its own connection to the
// same file. Every session waits at its first tick until all three have started, so each has read
// the trainee's progress before any stores its attempt: progress computed before the session would
// count 1 attempt for 3 stored.
TEST(Training, ConcurrentTrainsForOneTraineeCountEveryStoredAttempt) {
  if (kSanitizerBuild) GTEST_SKIP() << "three whole sessions: run in the Release build";
  const std::string dir = temp_dir("concurrent");
  const std::string path = dir + "/t.db";
  const db::Id trainee_id = db::Database::open(path).add_trainee({"Concurrent", "c1", std::nullopt}).id;
  constexpr int kWriters = 3;
  std::mutex mutex;
  std::condition_variable all_started;
  int started = 0;
  std::vector<std::string> errors(kWriters);
  std::vector<std::thread> writers;
  for (int w = 0; w < kWriters; ++w) {
    writers.emplace_back([&, w] {
      try {
        db::Database database = db::Database::open(path);
        const db::Trainee trainee = *database.find_trainee(trainee_id);
        training::TrainOptions options;
        options.devices = handling("expert").devices;
        options.recordings_dir = dir + "/recordings-" + std::to_string(w);
        bool first_tick = true;
        options.on_tick = [&](const engine::RealtimeLoop&) {
          if (!first_tick) return;
          first_tick = false;
          std::unique_lock lock(mutex);
          ++started;
          all_started.notify_all();
          all_started.wait_for(lock, std::chrono::seconds(120), [&] { return started == kWriters; });
        };
        training::train(database, fls(), trainee, options);
      } catch (const std::exception& e) {
        errors[static_cast<std::size_t>(w)] = e.what();
      }
    });
  }
  for (auto& t : writers) t.join();
  for (const auto& e : errors) EXPECT_EQ(e, "");
  db::Database database = db::Database::open(path);
  db::AttemptFilter filter;
  filter.trainee_id = trainee_id;
  const auto attempts = database.list_attempts(filter);
  ASSERT_EQ(attempts.size(), static_cast<std::size_t>(kWriters));
  int passes = 0;
  for (const auto& a : attempts) passes += a.effective_passed();
  const auto progress = database.get_progress(trainee_id, "thread-handling");
  ASSERT_TRUE(progress);
  EXPECT_EQ(progress->attempts, kWriters);
  EXPECT_EQ(progress->total_passes, passes);
  EXPECT_EQ(passes, kWriters);  // the expert passes every time
  // And the whole row is what recomputing from the stored attempts gives.
  training::refresh_progress(database, fls(), trainee_id);
  const auto recomputed = database.get_progress(trainee_id, "thread-handling");
  EXPECT_EQ(progress->consecutive_passes, recomputed->consecutive_passes);
  EXPECT_EQ(progress->status, recomputed->status);
  std::filesystem::remove_all(dir);
}

TEST(Training, OverhandKnotPulledTightAtHalfAMetrePerSecondStaysAnOverhandKnot) {
  // The physics test of the same name checks gaps and pass-throughs; here the knot module reads
  // the topology of every 10 ms frame while both ends are pulled apart at 0.5 m/s until it jams.
  using namespace physics;
  namespace scenes = physics::testing;
  const auto polyline = scenes::overhand_polyline(0.005, 0.03);
  const double length = scenes::polyline_length(polyline);
  ThreadModel model = make_model(scenes::nylon(length, static_cast<int>(length / 1.25e-3) + 1));
  Simulator sim(model);
  ThreadState state = make_state_along(model, polyline);
  const int last = model.node_count - 1;
  std::vector<ControlNode> controls = {scenes::pin(0, state.position.front()), scenes::pin(last, state.position.back())};
  const Vec3 a = state.position.front(), b = state.position.back(), apart = (a - b).normalized();
  double pulled = 0, force = 0;
  int frames = 0;
  for (int k = 0; k < 2000 && force < 2.0; ++k) {
    pulled += 0.5e-3;
    controls[0].position = a + apart * pulled;
    controls[1].position = b - apart * pulled;
    ASSERT_EQ(sim.step(state, controls, 1e-3).status, StepStatus::Ok);
    force = sim.control_forces()[0].norm();
    if (k % 10 == 0) {
      std::vector<std::pair<int, int>> pairs;
      for (const auto& c : sim.contacts()) pairs.emplace_back(c.link_a, c.link_b);
      ASSERT_EQ(to_string(topology::classify_knot(state.position, pairs).type), "overhand") << "at t = " << state.time << " s";
      ++frames;
    }
  }
  EXPECT_GE(force, 2.0);  // it jammed
  EXPECT_GT(frames, 10);
}

TEST(Training, ARescoreThatChangesAPassUpdatesProgress) {
  const std::string dir = temp_dir("progress");
  db::Database database = db::Database::open(dir + "/t.db");
  const db::Trainee trainee = database.add_trainee({"Novice", "c1", std::nullopt});
  training::TrainOptions options;
  options.devices = handling("novice").devices;
  options.recordings_dir = dir + "/recordings";
  const auto r = training::train(database, fls(), trainee, options);
  ASSERT_FALSE(r.assessment.score.passed);
  EXPECT_EQ(database.get_progress(trainee.id, "thread-handling")->total_passes, 0);
  // A rescore under a rubric that passes it: the effective pass changes, and so does progress.
  db::ScoreVersion lenient;
  lenient.rubric_version = "2";
  lenient.score = r.assessment.score.score;
  lenient.passed = true;
  database.add_rescore(r.attempt_id, lenient);
  training::refresh_progress(database, fls(), trainee.id);
  const auto progress = database.get_progress(trainee.id, "thread-handling");
  EXPECT_EQ(progress->total_passes, 1);
  EXPECT_EQ(progress->consecutive_passes, 1);
  EXPECT_EQ(progress->status, db::ProgressStatus::kOpen);
  std::filesystem::remove_all(dir);
}

namespace {
// The bundled knot-tying scene with the left grasper held still and the right instrument scripted.
training::SessionResult knot_tying_session(const std::string& right_trajectory, double duration) {
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/knot-tying.json";
  spec.devices = {"scripted:" + kRoot + "/data/trajectories/knot-tying-hold-left.json",
                  "scripted:" + kRoot + "/data/trajectories/" + right_trajectory};
  spec.max_duration = duration;
  return training::run_session(spec);
}
}  // namespace

TEST(Training, TheKnotTyingSceneRunsThroughTheLoopWithItsEnvironment) {
  // The FCL environment in the real-time loop: the instruments are posed from the devices, the
  // needle stays in the right instrument, the pre-made stitch reports its two punctures on the
  // marks (as pre-made events: they are not the trainee's punctures), and the pad's pull is
  // tracked for the assessment.
  const auto session = knot_tying_session("knot-tying-hold-right.json", 0.5);
  EXPECT_EQ(session.stats.physics_faults, 0u);
  EXPECT_EQ(session.stats.ticks, 500u);
  EXPECT_TRUE(session.trace.puncture_positions.empty());
  ASSERT_EQ(session.trace.target_marks.size(), 2u);
  int punctures = 0;
  for (const auto& e : session.trace.events) {
    if (e.kind != assess::EventKind::puncture) continue;
    ++punctures;
    EXPECT_TRUE(e.premade);
    EXPECT_NE(e.detail.find("0.00 mm from mark"), std::string::npos) << e.detail;  // on the mark (< 5 um)
  }
  EXPECT_EQ(punctures, 2);
  EXPECT_EQ(session.trace.tissue.size(), 500u);
  for (const auto& p : session.final_state.position) ASSERT_TRUE(std::isfinite(p.norm()));
}

namespace {
// Thread length from the puncture at `mark` to the end of the thread (the tail beyond the stitch),
// measured from the node nearest the mark.
double tail_beyond(const std::vector<physics::Vec3>& nodes, const physics::Vec3& mark) {
  std::size_t at = 0;
  for (std::size_t i = 1; i < nodes.size(); ++i) {
    if ((nodes[i] - mark).norm() < (nodes[at] - mark).norm()) at = i;
  }
  double length = 0;
  for (std::size_t i = at; i + 1 < nodes.size(); ++i) length += (nodes[i + 1] - nodes[i]).norm();
  return length;
}
}  // namespace

TEST(Training, DrawingTheNeedleBackPullsTheThreadThroughTheStitch) {
  // The needle driver backs 15 mm along its shaft over 1.5 s: the long end (in line with the shaft
  // to within 12 degrees) draws 14.7 mm of thread through both punctures, so the short tail beyond
  // the entry shortens by as much; the pull is the punctures' friction and drag, not a stuck thread.
  const auto session = knot_tying_session("knot-tying-draw-right.json", 2.0);
  EXPECT_EQ(session.stats.physics_faults, 0u);
  const auto& mark = session.trace.target_marks.at(0);
  const physics::Vec3 entry(mark[0], mark[1], mark[2]);
  const double before = tail_beyond(session.scene.initial.position, entry);
  const double after = tail_beyond(session.final_state.position, entry);
  // 2 mm: the node nearest the mark is up to half a link (0.6 mm) off the puncture at either end,
  // and the long end's sag takes up part of a millimetre.
  EXPECT_NEAR(before - after, 0.0147, 2e-3);
  double peak = 0;
  for (const auto& f : session.trace.instruments[1].thread_force) peak = std::max(peak, std::hypot(f[0], f[1], f[2]));
  // The driver holds the needle the whole attempt: the trace counts that as grasping (the force
  // statistics are taken while grasping).
  for (auto g : session.trace.instruments[1].grasping) ASSERT_EQ(g, 1);
  // Two punctures: 2 x 0.02 N of tissue drag plus Coulomb friction of the bends through them.
  EXPECT_GT(peak, 0.04);
  EXPECT_LT(peak, 0.25);
  double tissue = 0;
  for (const auto& f : session.trace.tissue.force) tissue = std::max(tissue, std::hypot(f[0], f[1], f[2]));
  EXPECT_LT(tissue, 0.5);
  // No knot holds the stitch: the slit it crosses stays open by nearly its whole 2 mm (the drawn
  // thread's tension in the tissue is a few hundredths of a newton against 1 N to close it).
  EXPECT_GT(session.trace.slit_gap, 0.9 * 2e-3);
  EXPECT_LE(session.trace.slit_gap, 2e-3);
}

// Guidance through training (issue 31): train() moves a trainee through an exercise's fading
// stages as the curriculum says, stores the level and the guidance metrics with each attempt,
// counts only unguided passes towards proficiency, honours an instructor's --guidance override,
// and a guided recording replays with its guidance to the same forces and state bit for bit.

TEST(TrainingGuidance, FadingMovesTheTraineeThroughTheStagesAndOnlyUnguidedPassesCount) {
  if (kSanitizerBuild) GTEST_SKIP() << "five whole sessions: run in the Release build";
  const std::string dir = temp_dir("guidance-fading");
  const curriculum::Curriculum c = guided_handling(dir);
  db::Database database = db::Database::open(dir + "/t.db");
  const db::Trainee trainee = database.add_trainee({"Guided Trainee", "c1", std::nullopt});
  training::TrainOptions options;
  options.devices = {"scripted:" + kRoot + "/data/trajectories/thread-handling-expert-left.json",
                     "scripted:" + kRoot + "/data/trajectories/thread-handling-expert-right.json"};
  options.recordings_dir = dir + "/recordings";

  const std::vector<double> expected_levels = {1.0, 0.5, 0.0};
  std::vector<training::TrainResult> results;
  for (std::size_t k = 0; k < expected_levels.size(); ++k) {
    results.push_back(training::train(database, c, trainee, options));
    const training::TrainResult& r = results.back();
    ASSERT_TRUE(r.assessment.score.passed) << k;
    ASSERT_TRUE(r.guidance_stage);
    EXPECT_EQ(r.guidance_stage->stage, k);
    EXPECT_EQ(r.guidance_level, expected_levels[k]);
    // Passed at a guided stage: not proficient; the first unguided pass makes it so.
    EXPECT_EQ(r.status == curriculum::ExerciseStatus::proficient, k == 2) << k;
  }
  db::AttemptFilter filter;
  filter.trainee_id = trainee.id;
  const auto attempts = database.list_attempts(filter);
  ASSERT_EQ(attempts.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    const nlohmann::json& m = attempts[k].record.metrics;
    EXPECT_EQ(metric(m, "guidance.level"), expected_levels[k]);
    EXPECT_EQ(db::guidance_level(m), expected_levels[k]);
    // The hand is on the reference (the same script): within rounding of it, so the cue is
    // (almost) nothing; the time under guidance is the session's while guided.
    EXPECT_LT(metric(m, "guidance.deviation_max"), 1e-6) << k;
    EXPECT_LT(metric(m, "guidance.force_mean"), 1e-3) << k;
    if (k < 2) {
      EXPECT_GT(metric(m, "guidance.time"), 6.0) << k;
    } else {
      EXPECT_EQ(metric(m, "guidance.time"), 0.0);
    }
  }
  const auto progress = database.get_progress(trainee.id, "handling");
  ASSERT_TRUE(progress);
  EXPECT_EQ(progress->status, db::ProgressStatus::kProficient);
  EXPECT_EQ(progress->attempts, 1);  // the unguided one
  EXPECT_EQ(progress->total_passes, 1);

  // An instructor's "full": level 1 again, stored, and not counted.
  options.guidance = training::GuidanceChoice::full;
  options.exercise_id = "handling";  // proficient: no longer the next open exercise
  const auto full = training::train(database, c, trainee, options);
  EXPECT_EQ(full.guidance_level, 1.0);
  EXPECT_EQ(database.get_progress(trainee.id, "handling")->attempts, 1);

  // The cohort report marks the learning curve by stage: each point's guidance level, and the JSON
  // export names it on guided points only.
  const db::CohortReport report = db::build_cohort_report(database, "c1");
  ASSERT_EQ(report.trainees.size(), 1u);
  ASSERT_EQ(report.trainees[0].exercises.size(), 1u);
  std::vector<double> curve_levels;
  for (const auto& point : report.trainees[0].exercises[0].curve) curve_levels.push_back(point.guidance_level);
  EXPECT_EQ(curve_levels, (std::vector<double>{1.0, 0.5, 0.0, 1.0}));
  const nlohmann::json exported = db::to_json(report);
  const nlohmann::json& curve = exported["trainees"][0]["exercises"][0]["learning_curve"];
  EXPECT_EQ(curve[1]["guidance_level"], 0.5);
  EXPECT_FALSE(curve[2].contains("guidance_level"));

  // The guided recording replays with its guidance: the same forces and state bit for bit.
  const std::string original = results[0].recording_path;
  const training::RecordingInfo info = training::recording_info(original);
  EXPECT_EQ(info.guidance.gains.level, 1.0);
  EXPECT_EQ(info.guidance.gains.mode, hw::GuidanceMode::nearest_ahead);
  EXPECT_NE(info.guidance.reference[0].find("thread-handling-expert-left.json"), std::string::npos);
  training::SessionSpec replay = training::replay_spec(original);
  replay.record_path = dir + "/replayed.lkrec";
  const training::SessionResult again = training::run_session(replay);
  EXPECT_EQ(again.state_hash, *info.final_state_hash);
  const hw::Recording a = hw::read_recording(original), b = hw::read_recording(replay.record_path);
  ASSERT_EQ(a.forces.size(), b.forces.size());
  for (std::size_t i = 0; i < a.forces.size(); ++i) {
    ASSERT_EQ(a.forces[i].size(), b.forces[i].size());
    for (std::size_t k = 0; k < a.forces[i].size(); ++k) ASSERT_EQ(a.forces[i][k].tip_force_D, b.forces[i][k].tip_force_D) << i << " " << k;
  }
  std::filesystem::remove_all(dir);
}

TEST(TrainingGuidance, AReferenceOffByFiveMillimetresIsFeltAsKTimesTheOffset) {
  // The session's own accounting: a hand 5 mm from where the reference is, at the reference's pace,
  // is pulled back by k * 5 mm (1 N at 200 N/m) all along, and the metrics say so.
  const std::string dir = temp_dir("guidance-offset");
  const auto write_still = [&](const std::string& name, double x) {
    // A tool held still for 1 s, its tip 12 cm below the pivot and x along x_D.
    const std::string path = dir + "/" + name;
    std::ofstream(path) << R"({"pivot": [0, 0, 0], "keyframes": [{"t": 0, "tip": [)" << x << R"(, 0, -0.12], "jaw": 0.5},
                                                                 {"t": 1, "tip": [)" << x << ", 0, -0.12]}]}";
    return path;
  };
  const std::string still = write_still("still.json", 0.0);
  const std::string shifted = write_still("shifted.json", 0.005);
  training::SessionSpec spec;
  spec.scene_path = kRoot + "/data/scenes/thread-handling.json";
  spec.devices[0] = "scripted:" + still;
  spec.guidance.reference[0] = "scripted:" + shifted;
  spec.guidance.gains.mode = hw::GuidanceMode::time_indexed;
  spec.guidance.gains.stiffness_N_per_m = 200;
  spec.guidance.gains.damping_Ns_per_m = 2;
  const training::SessionResult r = training::run_session(spec);
  EXPECT_TRUE(r.guided);
  EXPECT_NEAR(r.guidance[0].mean_force_N(), 200 * 0.005, 1e-9);
  EXPECT_NEAR(r.guidance[0].deviation_max_m, 0.005, 1e-12);
  EXPECT_EQ(r.guidance[1].ticks, 0u);
  // Bad gains are refused before the session, naming the field and the range.
  spec.guidance.gains.stiffness_N_per_m = 800;
  try {
    training::run_session(spec);
    FAIL() << "800 N/m accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("guidance.stiffness_N_per_m: is 800; allowed: a number from 0 to 500 N/m"), std::string::npos)
        << e.what();
  }
  // A reference must be deterministic: a trajectory or a recording, not a live device.
  spec.guidance.gains.stiffness_N_per_m = 200;
  spec.guidance.reference[0] = "igtl:localhost:18944";
  try {
    training::run_session(spec);
    FAIL() << "a live reference accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "guidance: reference.left: 'igtl:localhost:18944': a reference is a trajectory, a recording or the virtual trainee's plan "
              "(scripted:PATH, replay:PATH#STREAM, planned:PLAN)");
  }
  std::filesystem::remove_all(dir);
}

TEST(TrainingGuidance, TheGuidanceChoiceIsOffStageOrFull) {
  EXPECT_EQ(training::parse_guidance_choice("off"), training::GuidanceChoice::off);
  EXPECT_EQ(training::parse_guidance_choice("stage"), training::GuidanceChoice::stage);
  EXPECT_EQ(training::parse_guidance_choice("full"), training::GuidanceChoice::full);
  try {
    training::parse_guidance_choice("half");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "command line: --guidance: 'half' is not a guidance choice (allowed: off, stage, full)");
  }
}

// Invalid, not zero (issue 22.5): a session a simulator fault stopped is stored as an invalid
// attempt with its reason and counts neither for nor against proficiency; one the trainee ended is
// incomplete and counts as not passed, as before.
namespace {
training::TrainOptions expert_handling_options(const std::string& dir) {
  training::TrainOptions options;
  options.devices = handling("expert").devices;
  options.recordings_dir = dir + "/recordings";
  options.exercise_id = "thread-handling";
  return options;
}
}  // namespace

TEST(AttemptStatus, TheLoopsStopReasonDecidesBetweenInvalidIncompleteAndComplete) {
  training::SessionResult session;
  session.stats.stopped_because = "devices ended";
  EXPECT_EQ(training::attempt_status(session).first, db::AttemptStatus::kComplete);
  EXPECT_EQ(training::attempt_status(session).second, "");
  session.ended_early = "ended by the trainee (SIGINT) at 2.000 s";
  session.stats.stopped_because = "SIGINT";
  EXPECT_EQ(training::attempt_status(session), std::make_pair(db::AttemptStatus::kIncomplete, session.ended_early));
  for (const char* fault : {"fault limit", "recording failed"}) {
    training::SessionResult stopped;
    stopped.stats.stopped_because = fault;
    engine::LoopEvent e;
    e.kind = hw::EventKind::fault;
    e.t = 4.25;
    e.text = "physics NaN at solve: state restored, force to zero";
    stopped.events.push_back(e);
    const auto [status, reason] = training::attempt_status(stopped);
    EXPECT_EQ(status, db::AttemptStatus::kInvalid) << fault;
    EXPECT_EQ(reason, std::string("the simulator stopped the attempt (") + fault +
                          "): physics NaN at solve: state restored, force to zero at 4.250 s");
  }
}

// Pass, then a session whose recording fails a second in (the disk fills under it: the loop stops
// it, "recording failed"), then pass again: the middle attempt is stored invalid, leaves the
// progress row as the first pass left it, and does not break the run of consecutive passes.
TEST(AttemptStatus, AFaultStoppedAttemptIsStoredInvalidAndLeavesProgressUnchanged) {
  const std::string dir = temp_dir("fault");
  db::Database database = db::Database::open(dir + "/t.db");
  const db::Trainee trainee = database.add_trainee({"Ada", "c1", std::nullopt});
  const auto first = training::train(database, fls(), trainee, expert_handling_options(dir));
  ASSERT_TRUE(first.assessment.score.passed);
  EXPECT_EQ(first.assessment.status, db::AttemptStatus::kComplete);
  const db::ProgressRecord before = *database.get_progress(trainee.id, "thread-handling");
  EXPECT_EQ(before.consecutive_passes, 1);

  training::TrainOptions failing = expert_handling_options(dir);
  bool filled = false;
  failing.on_tick = [&](const engine::RealtimeLoop&) {
    if (filled) return;
    for (const auto& entry : std::filesystem::directory_iterator(dir + "/recordings")) {
      if (entry.path() != first.recording_path) filled = filled || lapknot::test::fill_disk_under(entry.path().string());
    }
  };
  const auto invalid = training::train(database, fls(), trainee, failing);
  ASSERT_TRUE(filled);
  EXPECT_EQ(invalid.assessment.status, db::AttemptStatus::kInvalid);
  EXPECT_EQ(invalid.session.stats.stopped_because, "recording failed");
  const db::Attempt stored = *database.get_attempt(invalid.attempt_id);
  EXPECT_EQ(stored.record.status, db::AttemptStatus::kInvalid);
  EXPECT_EQ(stored.record.status_reason.rfind("the simulator stopped the attempt (recording failed): recording stopped: ", 0), 0u)
      << stored.record.status_reason;
  EXPECT_FALSE(stored.record.passed);
  ASSERT_FALSE(stored.record.score_breakdown["reasons"].empty());
  EXPECT_EQ(stored.record.score_breakdown["reasons"][0].get<std::string>().rfind("invalid: the simulator stopped", 0), 0u);
  const db::ProgressRecord after = *database.get_progress(trainee.id, "thread-handling");
  EXPECT_EQ(after.consecutive_passes, before.consecutive_passes);
  EXPECT_EQ(after.total_passes, before.total_passes);
  EXPECT_EQ(after.attempts, before.attempts) << "an invalid attempt is not counted";
  EXPECT_EQ(after.status, before.status);
  EXPECT_EQ(training::pass_history(database, trainee.id, fls())["thread-handling"], std::vector<bool>{true});

  if (kSanitizerBuild) GTEST_SKIP() << "the third whole session runs in the Release build";
  const auto second = training::train(database, fls(), trainee, expert_handling_options(dir));
  ASSERT_TRUE(second.assessment.score.passed);
  EXPECT_EQ(database.get_progress(trainee.id, "thread-handling")->consecutive_passes, 2) << "the run is not broken";
  std::filesystem::remove_all(dir);
}

// Signed recordings through the session and train() (issue 22.5): a signed session replays bit for
// bit as an unsigned one does, train() stores the checksum of the signed bytes, and
// verify_recording_signature refuses a changed recording and another installation's key by name.
namespace {
training::SessionSpec signed_handling(const std::string& record, const hw::RecordingKey* key) {
  training::SessionSpec spec = handling("expert", record);
  spec.recording_key = key;
  return spec;
}

std::string error_of(const std::function<void()>& body) {
  try {
    body();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(SignedRecordings, ASignedSessionReplaysBitForBitAndVerifies) {
  const std::string dir = temp_dir("replay");
  const std::string key_path = dir + "/t.db.key";
  const hw::RecordingKey key = hw::load_or_create_recording_key(key_path);
  const auto signed_run = training::run_session(signed_handling(dir + "/signed.lkrec", &key));
  EXPECT_TRUE(training::verify_recording_signature(dir + "/signed.lkrec", key_path));
  if (!kSanitizerBuild) {  // a third whole session: the Release build
    const auto plain_run = training::run_session(signed_handling(dir + "/plain.lkrec", nullptr));
    EXPECT_EQ(signed_run.state_hash, plain_run.state_hash) << "signing changes nothing in the session";
    EXPECT_FALSE(training::verify_recording_signature(dir + "/plain.lkrec", key_path));
    EXPECT_FALSE(training::verify_recording_signature(dir + "/plain.lkrec", dir + "/no-such.key"))
        << "an unsigned recording needs no key";
  }
  const auto replayed = training::run_session(training::replay_spec(dir + "/signed.lkrec"));
  EXPECT_EQ(replayed.state_hash, signed_run.state_hash);
  const auto info = training::recording_info(dir + "/signed.lkrec");
  ASSERT_TRUE(info.final_state_hash);
  EXPECT_EQ(*info.final_state_hash, replayed.state_hash);
  EXPECT_TRUE(info.complete);

  // One byte changed in the middle: refused, naming the file and saying what happened.
  std::string bytes;
  {
    std::ifstream in(dir + "/signed.lkrec", std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  bytes[bytes.size() / 2] ^= 0x04;
  std::ofstream(dir + "/changed.lkrec", std::ios::binary) << bytes;
  const std::string changed = error_of([&] { training::verify_recording_signature(dir + "/changed.lkrec", key_path); });
  EXPECT_NE(changed.find(dir + "/changed.lkrec: signature: does not verify: the recording was changed after it was written"),
            std::string::npos)
      << changed;
  // Another installation's key.
  const std::string other_key = dir + "/other.db.key";
  hw::load_or_create_recording_key(other_key);
  const std::string other = error_of([&] { training::verify_recording_signature(dir + "/signed.lkrec", other_key); });
  EXPECT_NE(other.find("/signed.lkrec: signature: does not verify: the recording was signed with another installation's key"),
            std::string::npos)
      << other;
  // Signed, and no key here to check it with.
  const std::string keyless = error_of([&] { training::verify_recording_signature(dir + "/signed.lkrec", dir + "/none.key"); });
  EXPECT_NE(keyless.find("is signed, and the key to check it cannot be used"), std::string::npos) << keyless;
  std::filesystem::remove_all(dir);
}

TEST(SignedRecordings, TrainSignsTheRecordingWhoseChecksumItStores) {
  // train()'s code runs under the sanitizers in
  // AttemptStatus.AFaultStoppedAttemptIsStoredInvalidAndLeavesProgressUnchanged; this one more
  // whole session runs in the Release build.
  if (kSanitizerBuild) GTEST_SKIP() << "whole sessions: run in the Release build";
  ::unsetenv("LAPKNOT_KEY");  // the rule under test: beside the database, or the user's for PostgreSQL
  const std::string dir = temp_dir("train");
  db::Database database = db::Database::open(dir + "/t.db");
  const db::Trainee trainee = database.add_trainee({"Ada", "c1", std::nullopt});
  const hw::RecordingKey key = hw::load_or_create_recording_key(training::recording_key_path(dir + "/t.db"));
  training::TrainOptions options;
  options.devices = handling("expert").devices;
  options.recordings_dir = dir + "/recordings";
  options.recording_key = &key;
  const auto r = training::train(database, fls(), trainee,
                                 options);
  EXPECT_TRUE(training::verify_recording_signature(r.recording_path, dir + "/t.db.key"));
  EXPECT_EQ(database.get_attempt(r.attempt_id)->record.recording_checksum, training::recording_checksum(r.recording_path));
  EXPECT_EQ(training::recording_key_path("postgresql://u@h/d").find("/lapknot/recording.key"),
            training::recording_key_path("postgresql://u@h/d").size() - std::string("/lapknot/recording.key").size());
  std::filesystem::remove_all(dir);
}
