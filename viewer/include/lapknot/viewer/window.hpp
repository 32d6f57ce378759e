#pragma once
// The live view: a GLFW window with an OpenGL 3.3 core context that draws the newest Snapshot at
// the display's rate. The real-time loop publishes into an engine::SnapshotBuffer (lock-free triple
// buffer) and never waits for the window; the window redraws whatever is newest, so a slow display
// drops snapshots instead of slowing the simulation.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "lapknot/engine/snapshot.hpp"
#include "lapknot/viewer/camera.hpp"
#include "lapknot/viewer/input.hpp"
#include "lapknot/viewer/offscreen.hpp"
#include "lapknot/viewer/renderer.hpp"
#include "lapknot/viewer/scope.hpp"

namespace lapknot::viewer {

struct WindowSpec {
  std::string title = "lapknot";
  int width = 1280, height = 720;
  bool visible = true;
  bool vsync = true;  // swap at the display rate; off for benchmarks
};

class ViewerWindow {
 public:
  explicit ViewerWindow(WindowSpec spec = {});  // throws DisplayUnavailable without a display
  ~ViewerWindow();
  ViewerWindow(const ViewerWindow&) = delete;
  ViewerWindow& operator=(const ViewerWindow&) = delete;

  // Processes window events and refreshes keys() and the mouse deltas.
  void poll();
  bool should_close() const;     // closed, or Escape held
  bool close_requested() const;  // the window's close button (or request_close())
  void request_close();
  const KeyStates& keys() const { return keys_; }
  // Mouse motion and wheel since the previous call.
  MouseState take_mouse();

  // Draws into the back buffer at the current framebuffer size; present() shows it.
  void draw(const engine::Snapshot& snapshot, const CameraSpec& camera, const RenderOptions& options = {});
  void present();
  // The back buffer's pixels (call after draw, before present), top row first.
  Image read_pixels() const;
  int framebuffer_width() const;
  int framebuffer_height() const;
  Renderer& renderer() { return *renderer_; }

 private:
  struct Handle;
  std::unique_ptr<Handle> handle_;
  std::unique_ptr<Renderer> renderer_;
  KeyStates keys_;
  MouseState mouse_;
};

struct ViewStats {
  long frames_drawn = 0;
  long fresh_snapshots = 0;  // frames for which the buffer held a newer snapshot
  double seconds = 0;
  bool end_key = false;        // the live view ended on an end key (end_key_pressed: Escape, Enter)
  bool window_closed = false;  // ... or because the window was closed
  double frames_per_second() const { return seconds > 0 ? frames_drawn / seconds : 0; }
};

// Draws the newest snapshot of `buffer` until the window closes, an end key (Escape, Enter) is
// pressed or keep_going() returns false (ViewStats says which). With `input`, the keys drive it every frame (the caller reads its
// samples from another thread only through its own synchronisation; the lead wires this).
// after_input (optional) runs right after the input's update each frame: the place to hand its
// samples to the loop's thread under the caller's lock.
ViewStats run_live_view(engine::SnapshotBuffer& buffer, ViewerWindow& window, const CameraSpec& camera,
                        InstrumentKeyboardInput* input = nullptr, const std::function<bool()>& keep_going = {},
                        const std::function<void()>& after_input = {});
// The same through the laparoscope: `scope` follows the mouse and the R/F keys each frame
// (ScopeControls; with `input` the mouse drives an instrument, so the scope takes the middle
// button) and, when unplaced, is placed by default_scope() of the first snapshot.
ViewStats run_live_view(engine::SnapshotBuffer& buffer, ViewerWindow& window, ScopeControls& scope,
                        InstrumentKeyboardInput* input = nullptr, const std::function<bool()>& keep_going = {},
                        const std::function<void()>& after_input = {});
// What the replay shows now: frames[controls.frame()], with the replay state ("pause x0.5 frame
// 3/40") as its message unless the frame carries its own event message. `shown` keeps its
// capacity across calls.
void compose_replay_frame(const std::vector<engine::Snapshot>& frames, const ReplayControls& controls,
                          engine::Snapshot& shown);
// Plays recorded frames with ReplayControls (pause, scrub, speed) until the window closes, Escape
// is pressed or keep_going() returns false. Frame k of `frames` is shown while the controls' clock
// is between its time and the next one's (controls.frame()).
ViewStats run_replay_view(const std::vector<engine::Snapshot>& frames, ViewerWindow& window, const CameraSpec& camera,
                          ReplayControls& controls, const std::function<bool()>& keep_going = {});
// The replay through the laparoscope: the mouse (left drag, wheel) and R/F move `scope`.
ViewStats run_replay_view(const std::vector<engine::Snapshot>& frames, ViewerWindow& window, ScopeControls& scope,
                          ReplayControls& controls, const std::function<bool()>& keep_going = {});

}  // namespace lapknot::viewer
