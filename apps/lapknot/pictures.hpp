#pragma once
// What `lapknot view`, `review` and `serve` draw of an attempt: the trainee's heads-up facts from
// the exercise (title, steps, target time, force limit, score and reasons), whole-scene snapshots
// of a recording replayed bit for bit, and the instructor's pictures of the final knot.
#include <algorithm>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "lapknot/topology/knot_throws.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/training/attempt.hpp"
#include "lapknot/training/session.hpp"
#include "lapknot/training/tying.hpp"
#include "lapknot/viewer/camera.hpp"
#include "lapknot/viewer/coaching.hpp"
#include "lapknot/viewer/input.hpp"
#include "lapknot/viewer/offscreen.hpp"
#include "lapknot/viewer/scene_mesh.hpp"

namespace lapknot::cli {

// The exercise as the HUD states it.
struct TraineeHud {
  std::string exercise;                 // the exercise's title (else the scene's name)
  std::vector<viewer::CoachThrow> plan;  // the throws its knot needs
  double target_time = 0;               // s: the rubric's time criterion, else its cutoff
  double force_limit = 0;               // N: the rubric's lowest force criterion, else the thread's breaking load
};

inline TraineeHud trainee_hud(const curriculum::Exercise* exercise, const engine::Scene* scene) {
  TraineeHud hud;
  if (scene) {
    hud.exercise = scene->name;
    hud.force_limit = scene->model.breaking_load;
  }
  if (!exercise) return hud;
  hud.exercise = exercise->title;
  if (exercise->required_knot)
    for (const auto& t : training::parse_throw_plan(training::plan_for_knot(exercise->required_knot), "required_knot").throws)
      hud.plan.push_back({t.wraps, t.right});
  const auto& rubric = exercise->rubric;
  hud.target_time = rubric.cutoff_s;
  double force_limit = 0;
  for (const auto& c : rubric.criteria) {
    const bool at_most = c.op == assess::CompareOp::less_equal || c.op == assess::CompareOp::less;
    if (!at_most) continue;
    if (c.metric == rubric.time_metric) hud.target_time = c.threshold;
    if (c.metric.find("force") != std::string::npos && (force_limit == 0 || c.threshold < force_limit))
      force_limit = c.threshold;
  }
  if (force_limit > 0) hud.force_limit = force_limit;
  return hud;
}

// An event as a trainee would say it; "" for bookkeeping (grasps of node N, the scene's own stitch).
inline std::string trainee_message(const engine::LoopEvent& e) {
  switch (e.kind) {
    case hw::EventKind::breakage: return "the thread broke";
    case hw::EventKind::avulsion: return "tissue torn: too much pull";
    case hw::EventKind::puncture: return e.premade ? "" : "needle through the tissue";
    case hw::EventKind::fault: return e.text;
    case hw::EventKind::custom: return e.code == hw::kDeviceMessageEvent ? e.text : "";
    default: return "";
  }
}

// The last event worth telling the trainee (trainee_message), for 3 s after it: fed the session's
// events (a growing list) and the frame's time, in time order.
class EventTeller {
 public:
  const std::string& at(const std::vector<engine::LoopEvent>& events, double t) {
    for (; next_ < events.size() && events[next_].t <= t; ++next_) {
      std::string said = trainee_message(events[next_]);
      if (said.empty()) continue;
      message_ = std::move(said);
      until_ = events[next_].t + 3.0;
    }
    return t <= until_ ? message_ : kNothing;
  }

 private:
  inline static const std::string kNothing;
  std::size_t next_ = 0;
  std::string message_;
  double until_ = -1;
};

// The HUD lines of one frame: exercise, the step after `throws_done` throws, target, limit.
inline void apply_trainee_hud(engine::Snapshot& s, const TraineeHud& hud, std::size_t throws_done) {
  s.exercise = hud.exercise;
  s.step = viewer::step_text(hud.plan, throws_done);
  s.target_time = hud.target_time;
  s.force_limit = hud.force_limit;
}

// Throws the crossing tracker had formed by time t (formed, less undone).
inline std::size_t throws_formed_by(const std::vector<topology::ThrowEvent>& events, double t) {
  long count = 0;
  for (const auto& e : events) {
    if (e.time > t) break;
    if (e.kind == topology::ThrowEventKind::formed) ++count;
    if (e.kind == topology::ThrowEventKind::undone) --count;
  }
  return std::size_t(std::max(0L, count));
}

inline void apply_score(engine::Snapshot& s, const assess::ScoreResult& score) {
  s.finished = true;
  s.score = score.score;
  s.passed = score.passed;
  // How the score came about, then the rubric's sentences (failures, penalties, zeroing).
  std::string arithmetic = "time ";
  arithmetic += assess::format_number(score.time);
  arithmetic += " s, penalties ";
  arithmetic += assess::format_number(score.penalty_points);
  arithmetic += " points";
  s.score_reasons.assign(1, arithmetic);
  s.score_reasons.insert(s.score_reasons.end(), score.reasons.begin(), score.reasons.end());
  if (score.reasons.empty()) s.score_reasons.push_back(score.passed ? "every criterion met" : "not passed");
}

// The scene's pad, needle and instruments at their starting pose, for a RESULT.json (which has
// only the thread).
inline void add_scene_props(engine::Snapshot& s, const engine::Scene& scene) {
  s.thread_diameter = scene.model.diameter;
  if (!scene.environment) return;
  const auto& env = *scene.environment;
  if (const auto& pad = env.pad) s.pad = engine::PadView{true, pad->centre, pad->size, pad->marks, pad->slit_start, pad->slit_end};
  for (std::size_t k = 0; k < env.instruments.size() && k < 2; ++k) {
    const auto& def = env.instruments[k];
    auto& tool = s.instruments[k];
    tool.present = true;
    tool.pivot = def.pose.pivot;
    tool.direction = def.pose.direction.normalized();
    tool.tip = def.pose.pivot + def.pose.depth * tool.direction;
    tool.roll = def.pose.roll;
    tool.jaw_opening = def.pose.jaw_opening;
    tool.shaft_radius = def.geometry.shaft_radius;
    tool.jaw_length = def.geometry.jaw_length;
  }
}

// A recording replayed (bit for bit) into a whole-scene snapshot per frame, the HUD filled from
// the exercise (when given) and, on the last frame, its score and reasons.
struct ReplayedAttempt {
  training::SessionResult session;
  std::vector<engine::Snapshot> frames;
  std::optional<assess::ScoreResult> score;
};

// The frames of a session run with keep_snapshots, HUD filled (exercise optional; with it, the
// last frame carries the score and its reasons).
inline ReplayedAttempt attempt_frames(training::SessionResult session, const curriculum::Exercise* exercise) {
  ReplayedAttempt out;
  out.session = std::move(session);
  const TraineeHud hud = trainee_hud(exercise, &out.session.scene);
  out.frames = std::move(out.session.snapshots);
  EventTeller teller;
  for (engine::Snapshot& s : out.frames) {
    // knot_summary is already the session's crossing-tracker reading.
    apply_trainee_hud(s, hud, throws_formed_by(out.session.knot.tracked_events, s.t));
    s.message = teller.at(out.session.events, s.t);
  }
  if (exercise && !out.frames.empty()) {
    out.score = training::assess_session(out.session, *exercise).score;
    apply_score(out.frames.back(), *out.score);
  }
  return out;
}

// The live HUD (`run --view`, issue 26.3), filled on the session's thread in each snapshot it
// publishes (SessionSpec::on_snapshot): the exercise's lines (title, the step after the throws the
// tracker has formed, the time against the target, the force limit), the last event worth telling
// and the end key's hint. The session has put in the throws so far (knot_summary).
class LiveHud {
 public:
  explicit LiveHud(TraineeHud hud) : hud_(std::move(hud)) {}
  void operator()(engine::Snapshot& s, const engine::RealtimeLoop& loop, std::size_t throws_formed) {
    apply_trainee_hud(s, hud_, throws_formed);
    s.message = teller_.at(loop.events(), s.t);
    s.hint = viewer::kEndKeyHint;
  }

 private:
  TraineeHud hud_;
  EventTeller teller_;
};

// What the live window shows once the session is over: its last moment with, under an exercise,
// the score and its reasons, why it ended as the message, and how to leave.
inline engine::Snapshot live_end_snapshot(engine::Snapshot last, const training::SessionResult& session,
                                          const assess::ScoreResult* score) {
  if (score) apply_score(last, *score);
  last.finished = true;
  last.message = "session ended: " + (session.ended_early.empty() ? session.end_reason : session.ended_early);
  last.hint = "Esc, Enter or close the window to leave";
  return last;
}

inline ReplayedAttempt replay_attempt(const std::string& recording, const curriculum::Exercise* exercise,
                                      std::function<void(const engine::RealtimeLoop&)> on_tick = {}) {
  training::SessionSpec spec = training::replay_spec(recording);
  spec.keep_snapshots = true;
  spec.on_tick = std::move(on_tick);
  return attempt_frames(training::run_session(spec), exercise);
}

// The instructor's close-up of a knot: the thread and the pad, framed on the knot
// (viewer::knot_focus: its crossings nearest the pad's marks, at least 12 diameters round), no
// instruments in the way. The thread is drawn at its true diameter when there is a knot (a tight
// knot must not look interpenetrated); a thread touching itself nowhere is framed whole and keeps
// the visibility scale (at true size it would be under a pixel wide).
struct KnotPicture {
  engine::Snapshot snapshot;
  std::vector<Eigen::Vector3d> focus;
  bool knot = false;
  viewer::RenderOptions options;
};

inline KnotPicture knot_picture(const engine::Snapshot& scene) {
  KnotPicture picture;
  engine::Snapshot& s = picture.snapshot;
  s.t = s.elapsed = scene.t;
  s.thread = scene.thread;
  s.thread_parted = scene.thread_parted;
  s.thread_diameter = scene.thread_diameter;
  s.pad = scene.pad;
  // The knot is tied on the tissue: the cluster of contacts nearest the pad's marks (or its top).
  std::optional<Eigen::Vector3d> anchor;
  if (s.pad.present) {
    anchor = s.pad.centre + Eigen::Vector3d(0, 0, s.pad.size.z() / 2);
    if (!s.pad.marks.empty()) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (const auto& m : s.pad.marks) sum += m;
      anchor = sum / double(s.pad.marks.size());
    }
  }
  picture.focus = viewer::knot_focus(s.thread, s.thread_diameter, 12 * s.thread_diameter, anchor ? &*anchor : nullptr,
                                     &picture.knot);
  if (picture.knot) picture.options.scene.thread_radius_scale = 1.0;
  return picture;
}

// Writes PREFIX-top.png and PREFIX-side.png; returns their paths. Throws InputError when no
// picture can be made (no display or GL). on_tick follows the replay (e.g. Progress::session_ticks).
inline std::vector<std::string> render_attempt_pictures(const std::string& recording, const std::string& prefix,
                                                        std::function<void(const engine::RealtimeLoop&)> on_tick = {}) {
  training::SessionSpec spec = training::replay_spec(recording);
  spec.on_tick = std::move(on_tick);
  const training::SessionResult session = training::run_session(spec);
  engine::Snapshot scene = viewer::snapshot_from_points(session.final_state.position, session.scene.model.diameter);
  scene.t = session.final_state.time;
  engine::Snapshot with_pad = scene;
  add_scene_props(with_pad, session.scene);
  with_pad.thread_diameter = session.scene.model.diameter;
  const KnotPicture picture = knot_picture(with_pad);
  std::vector<std::string> written;
  try {
    for (auto [view, name] : {std::pair{viewer::CameraView::Top, "top"}, std::pair{viewer::CameraView::Side, "side"}}) {
      const std::string path = prefix + "-" + name + ".png";
      viewer::render_png(picture.snapshot, viewer::framing_camera(picture.focus, view), 800, 600, path, picture.options);
      written.push_back(path);
    }
  } catch (const viewer::DisplayUnavailable& e) {
    throw InputError("command line", "--pictures", std::string("cannot render offscreen here: ") + e.what());
  }
  return written;
}

}  // namespace lapknot::cli
