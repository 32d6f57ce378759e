// Haptic cues in whole sessions (issue 31): the square-throw double tap follows the crossing
// tracker's laid-down second throw of a scripted square tie and never comes in a granny; the cue
// gains a session runs with are recorded and a replay taps and buzzes alike, bit for bit; the
// virtual trainee's planned path is a reference that pulls a hand 5 mm off it back with k x 5 mm.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <unistd.h>

#include "lapknot/common/error.hpp"
#include "lapknot/hw/recording.hpp"
#include "lapknot/hw/replay.hpp"
#include "lapknot/hw/variation.hpp"
#include "lapknot/training/attempt.hpp"
#include "lapknot/training/session.hpp"
#include "lapknot/training/tying.hpp"

using namespace lapknot;

namespace {
const std::string kRoot = LAPKNOT_SOURCE_DIR;
const std::string kLongScene = kRoot + "/data/scenes/instrument-tie-long.json";

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizerBuild = true;
#else
constexpr bool kSanitizerBuild = false;
#endif

std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("lapknot-cues-" + std::to_string(::getpid()) + "-" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

// A scripted tie (data/trajectories/tie-KNOT-*.json) on the long tie scene, guided along its own
// script (the spring pulls with nothing: the hand is on the reference), with `cues`.
training::SessionSpec guided_tie(const std::string& knot, const hw::CueGains& cues) {
  training::SessionSpec spec;
  spec.scene_path = kLongScene;
  for (int i = 0; i < 2; ++i) {
    spec.devices[i] = "scripted:" + kRoot + "/data/trajectories/tie-" + knot + (i == 0 ? "-left.json" : "-right.json");
    spec.guidance.reference[i] = spec.devices[i];
  }
  spec.guidance.cues = cues;
  return spec;
}

// When each instrument's double taps started (the time its samples were read), seen every tick.
struct TapWatch {
  std::array<std::vector<double>, 2> starts;
  std::array<std::uint64_t, 2> seen{0, 0};
  void observe(const engine::RealtimeLoop& loop) {
    for (int i = 0; i < 2; ++i) {
      const std::uint64_t squares = loop.cues(i).stats().squares;
      if (squares > seen[i]) starts[i].push_back(loop.time() - loop.tick_length());
      seen[i] = squares;
    }
  }
};

// The tracker's laid-down events, by the throw's order among the throws not undone.
std::vector<const topology::ThrowEvent*> laid_down(const training::SessionResult& r) {
  std::vector<const topology::ThrowEvent*> laid;
  for (const auto& e : r.knot.tracked_events) {
    if (e.kind == topology::ThrowEventKind::laid_down) laid.push_back(&e);
  }
  return laid;
}

}  // namespace

TEST(SquareThrowCue, TheSecondThrowOfASquareTieIsTappedAsTheTrackerLaysItDownAndTheReplayTapsAlike) {
  if (kSanitizerBuild) GTEST_SKIP() << "two whole ties: run in the Release build";
  const std::string dir = temp_dir("square");
  hw::CueGains cues;
  cues.detent_N = 0.2;
  cues.vibration_N = 0.25;
  cues.square_N = 0.8;
  training::SessionSpec spec = guided_tie("square", cues);
  spec.record_path = dir + "/square.lkrec";
  TapWatch taps;
  spec.on_tick = [&taps](const engine::RealtimeLoop& loop) { taps.observe(loop); };
  const training::SessionResult r = training::run_session(spec);
  ASSERT_EQ(to_string(r.knot.final.type), "square");
  const auto laid = laid_down(r);
  ASSERT_GE(laid.size(), 2u) << "both throws laid down";
  // The first laid-down event of a throw of the other sense than the first throw's.
  const topology::ThrowEvent* second = nullptr;
  for (const auto* e : laid) {
    if (!second && e->state.sense != laid.front()->state.sense) second = e;
  }
  ASSERT_NE(second, nullptr);
  EXPECT_EQ(to_string(laid.front()->state.sense), "right");
  EXPECT_EQ(to_string(second->state.sense), "left");
  for (int i = 0; i < 2; ++i) {
    ASSERT_FALSE(taps.starts[i].empty()) << "hand " << i << " felt no tap";
    // From the tick after the tracker's verdict: within 1 ms of its laid-down time.
    EXPECT_GE(taps.starts[i].front(), second->time - 1e-9) << "hand " << i << ": a tap before the throw was laid";
    EXPECT_LE(taps.starts[i].front(), second->time + 1e-3 + 1e-9) << "hand " << i;
  }
  EXPECT_EQ(r.guidance_level, 1.0);

  // The recording carries the cue gains: a replay runs with them and sends the same forces.
  const training::RecordingInfo info = training::recording_info(spec.record_path);
  EXPECT_EQ(info.guidance.cues.detent_N, 0.2);
  EXPECT_EQ(info.guidance.cues.vibration_N, 0.25);
  EXPECT_EQ(info.guidance.cues.square_N, 0.8);
  EXPECT_EQ(info.guidance.cues.square_s, hw::CueGains{}.square_s);
  EXPECT_TRUE(info.guidance.cues.enabled);
  training::SessionSpec replay = training::replay_spec(spec.record_path);
  replay.record_path = dir + "/replayed.lkrec";
  TapWatch replay_taps;
  replay.on_tick = [&replay_taps](const engine::RealtimeLoop& loop) { replay_taps.observe(loop); };
  const training::SessionResult again = training::run_session(replay);
  EXPECT_EQ(again.state_hash, r.state_hash);
  EXPECT_EQ(replay_taps.starts, taps.starts);
  const hw::Recording a = hw::read_recording(spec.record_path), b = hw::read_recording(replay.record_path);
  ASSERT_EQ(a.forces.size(), b.forces.size());
  for (std::size_t i = 0; i < a.forces.size(); ++i) {
    ASSERT_EQ(a.forces[i].size(), b.forces[i].size());
    for (std::size_t k = 0; k < a.forces[i].size(); ++k) ASSERT_EQ(a.forces[i][k].tip_force_D, b.forces[i][k].tip_force_D) << i << " " << k;
  }
  std::filesystem::remove_all(dir);
}

TEST(SquareThrowCue, AGrannysSecondThrowIsLaidDownUntapped) {
  if (kSanitizerBuild) GTEST_SKIP() << "a whole tie: run in the Release build";
  training::SessionSpec spec = guided_tie("granny", hw::CueGains{});
  TapWatch taps;
  spec.on_tick = [&taps](const engine::RealtimeLoop& loop) { taps.observe(loop); };
  const training::SessionResult r = training::run_session(spec);
  ASSERT_EQ(to_string(r.knot.final.type), "granny");
  const auto laid = laid_down(r);
  ASSERT_GE(laid.size(), 2u) << "both throws laid down: the cue had its chance";
  for (const auto* e : laid) EXPECT_EQ(to_string(e->state.sense), "right");
  EXPECT_TRUE(taps.starts[0].empty());
  EXPECT_TRUE(taps.starts[1].empty());
}

TEST(SquareThrowCue, CueGainsOutsideTheirRangesAreRefusedBeforeTheSession) {
  training::SessionSpec spec = guided_tie("square", hw::CueGains{});
  spec.guidance.cues.square_N = 1.5;
  try {
    training::run_session(spec);
    FAIL() << "a 1.5 N tap accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "guidance: guidance.cues.square_N: is 1.5; allowed: a number from 0 to 1 N");
  }
}

// The planned path (training::planned_reference): the single throw tied by the steady hand on the
// short tie scene, recorded. A trainee who plays that recording 5 mm off in every hand is pulled
// back by k x 5 mm (1 N at the default 200 N/m) at every tick: time_indexed, at the plan's pace, so
// the damper adds nothing. The session resolves "planned:single" itself, to the same path.
TEST(PlannedReference, AHandFiveMillimetresOffTheVirtualTraineesPlanIsPulledBackByKTimesFiveMillimetres) {
  if (kSanitizerBuild) GTEST_SKIP() << "three whole ties: run in the Release build";
  const std::string dir = temp_dir("planned");
  const std::string scene = kRoot + "/data/scenes/instrument-tie.json";
  training::SessionSpec base;
  base.record_path = dir + "/planned.lkrec";
  const auto planned = training::planned_reference(scene, training::parse_throw_plan("single"), 1e-3, base);
  ASSERT_TRUE(planned[0] && planned[1]);
  ASSERT_GT(planned[0]->tip_D.size(), 3000u) << "a throw takes seconds";
  EXPECT_EQ(planned[0]->source, "planned:single");
  // The path moves: it is a plan, not a pose.
  double travel = 0;
  for (std::size_t k = 1; k < planned[1]->tip_D.size(); ++k) travel += (planned[1]->tip_D[k] - planned[1]->tip_D[k - 1]).norm();
  EXPECT_GT(travel, 0.05);

  const std::array<Eigen::Vector3d, 2> offsets = {Eigen::Vector3d(0.005, 0, 0), Eigen::Vector3d(0, -0.003, 0.004)};
  std::array<std::unique_ptr<hw::InstrumentDevice>, 2> hands;
  training::SessionSpec spec;
  spec.scene_path = scene;
  spec.loop.couple_instruments = true;  // as the planned tie ran (attach_policy)
  for (int i = 0; i < 2; ++i) {
    hw::HandVariation off;
    off.tip_offset_m = offsets[i];
    hands[i] = std::make_unique<hw::VariedDevice>(std::make_unique<hw::ReplayDevice>(base.record_path, i == 0 ? "left" : "right"), off);
    hands[i]->open();
    spec.device_objects[i] = hands[i].get();
    spec.guidance.reference[i] = "planned:single";
  }
  spec.guidance.gains.mode = hw::GuidanceMode::time_indexed;
  const double k = spec.guidance.gains.stiffness_N_per_m;
  EXPECT_EQ(k, 200.0) << "the documented default";
  int checked = 0;
  spec.on_tick = [&](const engine::RealtimeLoop& loop) {
    if (loop.tick_count() > planned[0]->tip_D.size()) return;  // past the plan's end
    for (int i = 0; i < 2; ++i) {
      const Eigen::Vector3d expected = -k * offsets[static_cast<std::size_t>(i)];
      ASSERT_NEAR((loop.guidance(i).force_D() - expected).norm(), 0.0, 1e-9) << "hand " << i << " tick " << loop.tick_count();
      ASSERT_NEAR((loop.guidance(i).reference_point_D() - planned[static_cast<std::size_t>(i)]->tip_D[loop.tick_count() - 1]).norm(), 0.0, 0.0);
    }
    ++checked;
  };
  const training::SessionResult r = training::run_session(spec);
  EXPECT_GT(checked, 3000);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(r.guidance[i].mean_force_N(), k * 0.005, 1e-9) << i;
    EXPECT_NEAR(r.guidance[i].deviation_max_m, 0.005, 1e-12) << i;
  }
  std::filesystem::remove_all(dir);
}

// Through train(): the stage's cue amplitudes and the planned reference reach the session and its
// recording. The exercise names its own reference; --guidance-reference planned replaces it with the
// virtual trainee's plan for its knot (overhand: the single throw). An exercise without guidance
// refuses the option before any session.
TEST(PlannedReference, TrainGuidesAlongThePlanWhenAskedAndRecordsTheStagesCues) {
  if (kSanitizerBuild) GTEST_SKIP() << "two whole ties: run in the Release build";
  const std::string dir = temp_dir("train");
  const std::string data = kRoot + "/data";
  const std::string text = R"({"schema_version": 1, "id": "guided", "title": "Guided", "modules": [
    {"id": "m", "title": "M", "exercises": [
      {"id": "single", "title": "Single throw", "scene": ")" + data + R"(/scenes/instrument-tie.json",
       "instruments": {"left": "grasper", "right": "needle_driver"}, "required_knot": "overhand",
       "rubric": {"version": 1, "cutoff_s": 120, "criteria": [{"metric": "time", "op": "<=", "threshold": 30}]},
       "proficiency": {"consecutive": 1, "additional": 0}, "prerequisites": [], "practice_cap": 10,
       "guidance": {"reference": {"left": ")" + data + R"(/trajectories/tie-single-left.json"},
                    "cues": {"detent_N": 0.3, "square_N": 0.9},
                    "stages": [{"level": 1, "passes": 1, "cues": {"vibration_N": 0.1}}, {"level": 0}]}},
      {"id": "unguided", "title": "Unguided", "scene": ")" + data + R"(/scenes/instrument-tie.json",
       "instruments": {"left": "grasper", "right": "needle_driver"}, "required_knot": "overhand",
       "rubric": {"version": 1, "cutoff_s": 120, "criteria": [{"metric": "time", "op": "<=", "threshold": 30}]},
       "proficiency": {"consecutive": 1, "additional": 0}, "prerequisites": [], "practice_cap": 10}]}]})";
  std::ofstream(dir + "/guided.json") << text;
  const curriculum::Curriculum c = curriculum::load_curriculum(dir + "/guided.json");
  db::Database database = db::Database::open(dir + "/t.db");
  const db::Trainee trainee = database.add_trainee({"Planned Trainee", "c1", std::nullopt});
  training::TrainOptions options;
  options.devices = {"scripted:" + data + "/trajectories/tie-single-left.json", "scripted:" + data + "/trajectories/tie-single-right.json"};
  options.recordings_dir = dir + "/recordings";
  options.exercise_id = "single";
  options.guidance_reference = "planned";
  const training::TrainResult r = training::train(database, c, trainee, options);
  EXPECT_EQ(r.guidance_level, 1.0);
  const training::RecordingInfo info = training::recording_info(r.recording_path);
  EXPECT_EQ(info.guidance.reference[0], "planned:single");
  EXPECT_EQ(info.guidance.reference[1], "planned:single");
  EXPECT_EQ(info.guidance.cues.detent_N, 0.3);
  EXPECT_EQ(info.guidance.cues.vibration_N, 0.1);
  EXPECT_EQ(info.guidance.cues.square_N, 0.9);
  // Both hands were guided, the right one too (the exercise's own reference has only a left).
  EXPECT_GT(r.session.guidance[1].guided_ticks, 1000u);
  // The scripted expert's tie and the virtual trainee's plan are two ties of one throw: not the
  // same path (0.67 mm apart at most, measured), but close.
  EXPECT_GT(r.session.guidance[1].deviation_max_m, 0.0);
  EXPECT_LT(r.session.guidance[1].deviation_max_m, 5e-3);

  options.exercise_id = "unguided";
  try {
    training::train(database, c, trainee, options);
    FAIL() << "--guidance-reference accepted for an exercise without guidance";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "command line: --guidance-reference: exercise 'unguided' declares no guidance (its stages and gains): "
                                     "nothing to guide along the planned path");
  }
  std::filesystem::remove_all(dir);
}
