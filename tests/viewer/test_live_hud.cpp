// What the live `run --view` path puts in the snapshots it publishes (issue 26.3), GL-free: the
// session fills each with the throws so far, and LiveHud (apps/lapknot/pictures.hpp) with the
// exercise's title, the step, the time against the target, the force limit, the last event worth
// telling and the end key's hint; once over, live_end_snapshot adds the score and its reasons.
#include <gtest/gtest.h>

#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/training/attempt.hpp"
#include "lapknot/training/session.hpp"
#include "lapknot/viewer/hud.hpp"
#include "pictures.hpp"

using namespace lapknot;

namespace {
const std::string kData = std::string(LAPKNOT_SOURCE_DIR) + "/data/";

// An exercise of the bundled curriculum, which is read once.
const curriculum::Exercise& exercise_of(const std::string& id) {
  static const curriculum::Curriculum course = curriculum::load_curriculum(kData + "curricula/fls-knot-tying.json");
  return *course.find(id);
}

struct LiveRun {
  training::SessionResult session;
  engine::Snapshot latest;  // the newest the viewer would draw
};

// A short session of an exercise as `run --view --exercise ID` runs it, without the window.
LiveRun live_run(const curriculum::Exercise& exercise, const std::string& left, const std::string& right, double seconds) {
  engine::SnapshotBuffer buffer;
  training::SessionSpec spec;
  spec.scene_path = exercise.scene_path.string();
  spec.devices = {"scripted:" + kData + "trajectories/" + left, "scripted:" + kData + "trajectories/" + right};
  spec.max_duration = seconds;
  spec.snapshots = &buffer;
  spec.keep_snapshots = true;  // the same fields, every frame
  spec.exercise = exercise.title;
  const engine::Scene scene = engine::load_scene(spec.scene_path);
  spec.on_snapshot = cli::LiveHud(cli::trainee_hud(&exercise, &scene));
  LiveRun run;
  run.session = training::run_session(spec);
  buffer.latest(run.latest);
  return run;
}
}  // namespace

TEST(LiveHud, AKnotExercisesSnapshotsCarryItsTitleStepTargetLimitAndTheEndKey) {
  const curriculum::Exercise& exercise = exercise_of("square-knot");
  const LiveRun run = live_run(exercise, "knot-tying-hold-left.json", "knot-tying-hold-right.json", 0.3);
  ASSERT_FALSE(run.session.snapshots.empty());
  for (const engine::Snapshot* s : {&run.latest, &run.session.snapshots.back()}) {
    EXPECT_EQ(s->exercise, "Square knot");
    EXPECT_EQ(s->step, "throw 1 of 2: wrap once round the left jaws, pull the tail through");
    EXPECT_EQ(s->target_time, 90.0);  // the rubric's time criterion
    EXPECT_GT(s->force_limit, 0.0);
    EXPECT_EQ(s->hint, viewer::kEndKeyHint);
    EXPECT_FALSE(s->finished);
    EXPECT_GT(s->t, 0.25);  // published as it ran, to its last frames
    EXPECT_TRUE(s->pad.present);
  }
  EXPECT_EQ(run.latest.knot_summary, "no throw yet");
  // The HUD lays it out: the title, the step, "0:00 / target 1:30", both bars with the limit.
  viewer::HudLayout layout;
  viewer::layout_hud(run.latest, 1280, 720, layout);
  ASSERT_NE(layout.find(viewer::HudRole::Time), nullptr);
  EXPECT_EQ(layout.find(viewer::HudRole::Time)->text, "0:00 / target 1:30");
  ASSERT_NE(layout.find(viewer::HudRole::Hint), nullptr);
  EXPECT_EQ(layout.find(viewer::HudRole::Hint)->text, "Esc or Enter: end the attempt");
  EXPECT_TRUE(layout.bars[0].present && layout.bars[0].has_limit);
  EXPECT_EQ(layout.find(viewer::HudRole::Score), nullptr);
}

TEST(LiveHud, TheEndShowsTheScoreItsReasonsAndWhyItEnded) {
  const curriculum::Exercise& exercise = exercise_of("needle-handoff");
  LiveRun run = live_run(exercise, "needle-handoff-expert-left.json", "needle-handoff-expert-right.json", 1.0);
  // The hand-off's events are told in the trainee's words while they are fresh (3 s).
  bool told = false;
  for (const auto& s : run.session.snapshots) told = told || !s.message.empty();
  EXPECT_FALSE(told) << "grasps and the pre-made stitch are bookkeeping, not messages";
  const assess::ScoreResult score = training::assess_session(run.session, exercise).score;
  const engine::Snapshot end = cli::live_end_snapshot(run.latest, run.session, &score);
  EXPECT_TRUE(end.finished);
  EXPECT_EQ(end.score, score.score);
  EXPECT_EQ(end.passed, score.passed);
  ASSERT_FALSE(end.score_reasons.empty());
  EXPECT_EQ(end.score_reasons.front().rfind("time ", 0), 0u);
  EXPECT_EQ(end.message, "session ended: duration");
  EXPECT_EQ(end.hint, "Esc, Enter or close the window to leave");
  viewer::HudLayout layout;
  viewer::layout_hud(end, 1280, 720, layout);
  ASSERT_NE(layout.find(viewer::HudRole::Score), nullptr);
  EXPECT_TRUE(layout.panel);
}
