#include "lapknot/viewer/window.hpp"

#include <GLFW/glfw3.h>

#include <chrono>
#include <cstdio>

#include "gl.hpp"
#include "glfw_session.hpp"

namespace lapknot::viewer {
namespace {

constexpr std::pair<int, Key> kKeyMap[] = {
    {GLFW_KEY_W, Key::W},         {GLFW_KEY_A, Key::A},         {GLFW_KEY_S, Key::S},
    {GLFW_KEY_D, Key::D},         {GLFW_KEY_Q, Key::Q},         {GLFW_KEY_E, Key::E},
    {GLFW_KEY_Z, Key::Z},         {GLFW_KEY_X, Key::X},         {GLFW_KEY_C, Key::C},
    {GLFW_KEY_I, Key::I},         {GLFW_KEY_J, Key::J},         {GLFW_KEY_K, Key::K},
    {GLFW_KEY_L, Key::L},         {GLFW_KEY_U, Key::U},         {GLFW_KEY_O, Key::O},
    {GLFW_KEY_N, Key::N},         {GLFW_KEY_M, Key::M},         {GLFW_KEY_B, Key::B},
    {GLFW_KEY_R, Key::R},         {GLFW_KEY_F, Key::F},
    {GLFW_KEY_SPACE, Key::Space}, {GLFW_KEY_LEFT, Key::Left},   {GLFW_KEY_RIGHT, Key::Right},
    {GLFW_KEY_UP, Key::Up},       {GLFW_KEY_DOWN, Key::Down},   {GLFW_KEY_HOME, Key::Home},
    {GLFW_KEY_END, Key::End},     {GLFW_KEY_TAB, Key::Tab},     {GLFW_KEY_ESCAPE, Key::Escape},
    {GLFW_KEY_ENTER, Key::Enter},
};

void on_scroll(GLFWwindow* window, double, double y_offset) {
  auto* mouse = static_cast<MouseState*>(glfwGetWindowUserPointer(window));
  if (mouse) mouse->scroll += y_offset;
}

}  // namespace

struct ViewerWindow::Handle {
  GLFWwindow* window = nullptr;
  double last_x = 0, last_y = 0;
  bool has_cursor = false;
  ~Handle() {
    if (window) glfwDestroyWindow(window);
    detail::release_glfw();
  }
};

ViewerWindow::ViewerWindow(WindowSpec spec) {
  std::string why;
  if (!detail::acquire_glfw(why)) throw DisplayUnavailable("no window: " + why);
  handle_ = std::make_unique<Handle>();
  detail::hint_core_profile();
  glfwWindowHint(GLFW_VISIBLE, spec.visible ? GLFW_TRUE : GLFW_FALSE);
  glfwWindowHint(GLFW_DEPTH_BITS, 24);
  handle_->window = glfwCreateWindow(spec.width, spec.height, spec.title.c_str(), nullptr, nullptr);
  if (!handle_->window)
    throw DisplayUnavailable("no window: GLFW cannot create a GL 3.3 core window: " + detail::last_glfw_error());
  glfwMakeContextCurrent(handle_->window);
  glfwSwapInterval(spec.vsync ? 1 : 0);
  glfwSetWindowUserPointer(handle_->window, &mouse_);
  glfwSetScrollCallback(handle_->window, on_scroll);
  renderer_ = std::make_unique<Renderer>();
}

ViewerWindow::~ViewerWindow() {
  if (handle_ && handle_->window) glfwMakeContextCurrent(handle_->window);
  renderer_.reset();
}

void ViewerWindow::poll() {
  glfwPollEvents();
  GLFWwindow* w = handle_->window;
  for (const auto& [glfw_key, key] : kKeyMap) keys_.set(key, glfwGetKey(w, glfw_key) == GLFW_PRESS);
  double x = 0, y = 0;
  glfwGetCursorPos(w, &x, &y);
  if (handle_->has_cursor) {
    mouse_.dx_px += x - handle_->last_x;
    mouse_.dy_px += y - handle_->last_y;
  }
  handle_->last_x = x;
  handle_->last_y = y;
  handle_->has_cursor = true;
  mouse_.left = glfwGetMouseButton(w, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
  mouse_.right = glfwGetMouseButton(w, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
  mouse_.middle = glfwGetMouseButton(w, GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS;
}

MouseState ViewerWindow::take_mouse() {
  MouseState taken = mouse_;
  mouse_.dx_px = mouse_.dy_px = mouse_.scroll = 0;
  return taken;
}

bool ViewerWindow::should_close() const { return close_requested() || keys_[Key::Escape]; }
bool ViewerWindow::close_requested() const { return glfwWindowShouldClose(handle_->window); }
void ViewerWindow::request_close() { glfwSetWindowShouldClose(handle_->window, GLFW_TRUE); }

int ViewerWindow::framebuffer_width() const {
  int w = 0, h = 0;
  glfwGetFramebufferSize(handle_->window, &w, &h);
  return w;
}

int ViewerWindow::framebuffer_height() const {
  int w = 0, h = 0;
  glfwGetFramebufferSize(handle_->window, &w, &h);
  return h;
}

void ViewerWindow::draw(const engine::Snapshot& snapshot, const CameraSpec& camera, const RenderOptions& options) {
  glfwMakeContextCurrent(handle_->window);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  const int w = framebuffer_width(), h = framebuffer_height();
  if (w > 0 && h > 0) renderer_->draw(snapshot, camera, w, h, options);  // minimised: nothing to draw
}

void ViewerWindow::present() { glfwSwapBuffers(handle_->window); }

Image ViewerWindow::read_pixels() const {
  glfwMakeContextCurrent(handle_->window);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glFinish();
  Image image;
  image.width = framebuffer_width();
  image.height = framebuffer_height();
  image.rgba = read_framebuffer_rgba(image.width, image.height);
  return image;
}

namespace {

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// The live loop with a camera chosen per frame from the snapshot and the mouse (the mouse only
// when no instrument takes it: `input` null).
template <class CameraOf>
ViewStats live_view(engine::SnapshotBuffer& buffer, ViewerWindow& window, CameraOf camera_of,
                    InstrumentKeyboardInput* input, const std::function<bool()>& keep_going,
                    const std::function<void()>& after_input) {
  ViewStats stats;
  engine::Snapshot snapshot;  // reused: its vectors keep their capacity across frames
  const auto start = Clock::now();
  auto previous = start;
  while (!window.should_close() && !end_key_pressed(window.keys()) && (!keep_going || keep_going())) {
    window.poll();
    const auto now = Clock::now();
    const double dt = seconds_between(previous, now);
    const MouseState mouse = window.take_mouse();
    if (input) {
      // While the middle button is held the mouse is the scope's (ScopeControls), not the instrument's.
      MouseState to_instrument = mouse;
      if (mouse.middle) to_instrument.dx_px = to_instrument.dy_px = to_instrument.scroll = 0;
      input->update(window.keys(), to_instrument, dt);
      if (after_input) after_input();
    }
    previous = now;
    if (buffer.latest(snapshot)) ++stats.fresh_snapshots;
    window.draw(snapshot, camera_of(snapshot, mouse, dt));
    window.present();
    ++stats.frames_drawn;
  }
  stats.seconds = seconds_between(start, Clock::now());
  stats.end_key = end_key_pressed(window.keys());
  stats.window_closed = window.close_requested();
  return stats;
}

}  // namespace

ViewStats run_live_view(engine::SnapshotBuffer& buffer, ViewerWindow& window, const CameraSpec& camera,
                        InstrumentKeyboardInput* input, const std::function<bool()>& keep_going,
                        const std::function<void()>& after_input) {
  return live_view(buffer, window, [&](const engine::Snapshot&, const MouseState&, double) { return camera; }, input,
                   keep_going, after_input);
}

ViewStats run_live_view(engine::SnapshotBuffer& buffer, ViewerWindow& window, ScopeControls& scope,
                        InstrumentKeyboardInput* input, const std::function<bool()>& keep_going,
                        const std::function<void()>& after_input) {
  auto camera_of = [&](const engine::Snapshot& snapshot, const MouseState& mouse, double dt) {
    if (!scope.placed() && (!snapshot.thread.empty() || snapshot.pad.present)) scope.place(default_scope(snapshot));
    scope.update(window.keys(), mouse, dt, input != nullptr);
    return scope.camera();
  };
  return live_view(buffer, window, camera_of, input, keep_going, after_input);
}

void compose_replay_frame(const std::vector<engine::Snapshot>& frames, const ReplayControls& controls,
                          engine::Snapshot& shown) {
  if (frames.empty()) return;
  const std::size_t index = std::min(controls.frame(), frames.size() - 1);
  shown = frames[index];
  if (shown.message.empty()) {
    char status[96];
    std::snprintf(status, sizeof status, "%s x%.3g  frame %zu/%zu", controls.playing() ? "play" : "pause",
                  controls.speed(), index + 1, frames.size());
    shown.message = status;
  }
}

namespace {

template <class CameraOf>
ViewStats replay_view(const std::vector<engine::Snapshot>& frames, ViewerWindow& window, CameraOf camera_of,
                      ReplayControls& controls, const std::function<bool()>& keep_going) {
  ViewStats stats;
  if (frames.empty()) return stats;
  const auto start = Clock::now();
  auto previous = start;
  engine::Snapshot shown;
  while (!window.should_close() && (!keep_going || keep_going())) {
    window.poll();
    const auto now = Clock::now();
    const double dt = seconds_between(previous, now);
    controls.update(window.keys(), dt);
    previous = now;
    compose_replay_frame(frames, controls, shown);
    window.draw(shown, camera_of(window.take_mouse(), dt));
    window.present();
    ++stats.frames_drawn;
  }
  stats.seconds = seconds_between(start, Clock::now());
  return stats;
}

}  // namespace

ViewStats run_replay_view(const std::vector<engine::Snapshot>& frames, ViewerWindow& window, const CameraSpec& camera,
                          ReplayControls& controls, const std::function<bool()>& keep_going) {
  return replay_view(frames, window, [&](const MouseState&, double) { return camera; }, controls, keep_going);
}

ViewStats run_replay_view(const std::vector<engine::Snapshot>& frames, ViewerWindow& window, ScopeControls& scope,
                          ReplayControls& controls, const std::function<bool()>& keep_going) {
  if (!scope.placed() && !frames.empty()) scope.place(default_scope(frames.front()));
  return replay_view(frames, window, [&](const MouseState& mouse, double dt) {
    scope.update(window.keys(), mouse, dt, false);
    return scope.camera();
  }, controls, keep_going);
}

}  // namespace lapknot::viewer
