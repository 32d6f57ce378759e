#pragma once
// Pictures of an attempt for instructors: the final knot, close up, from two directions, rendered
// offscreen from the state the attempt's recording replays to.
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "lapknot/training/session.hpp"
#include "lapknot/viewer/camera.hpp"
#include "lapknot/viewer/offscreen.hpp"
#include "lapknot/viewer/scene_mesh.hpp"

namespace lapknot::cli {

// Writes PREFIX-top.png and PREFIX-side.png; returns their paths. Throws InputError when no
// picture can be made (no display or GL). on_tick follows the replay (e.g. Progress::session_ticks).
inline std::vector<std::string> render_attempt_pictures(const std::string& recording, const std::string& prefix,
                                                        std::function<void(const engine::RealtimeLoop&)> on_tick = {}) {
  training::SessionSpec spec = training::replay_spec(recording);
  spec.on_tick = std::move(on_tick);
  const training::SessionResult session = training::run_session(spec);
  const auto& points = session.final_state.position;
  engine::Snapshot snapshot = viewer::snapshot_from_points(points, session.scene.model.diameter);
  snapshot.t = snapshot.elapsed = session.final_state.time;
  // Close in on the knot: the nodes in contact with non-neighbours, or the whole thread.
  auto focus = viewer::self_contact_points(points, 2.5 * session.scene.model.diameter, 4);
  if (focus.size() < 2) focus = points;
  std::vector<std::string> written;
  try {
    for (auto [view, name] : {std::pair{viewer::CameraView::Top, "top"}, std::pair{viewer::CameraView::Side, "side"}}) {
      const std::string path = prefix + "-" + name + ".png";
      viewer::render_png(snapshot, viewer::framing_camera(focus, view), 800, 600, path);
      written.push_back(path);
    }
  } catch (const viewer::DisplayUnavailable& e) {
    throw InputError("command line", "--pictures", std::string("cannot render offscreen here: ") + e.what());
  }
  return written;
}

}  // namespace lapknot::cli
