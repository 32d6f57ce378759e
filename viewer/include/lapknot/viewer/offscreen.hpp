#pragma once
// Pictures without a window: an OpenGL 3.3 core context with no visible surface renders a
// Snapshot into a framebuffer object, and the pixels go to a PNG (libpng).
//
// The context comes from EGL's Mesa "surfaceless" platform when it exists (no X server needed at
// all: reports on a headless machine), otherwise from a hidden GLFW window (needs a display, e.g.
// Xvfb). LAPKNOT_VIEWER_BACKEND=egl or =glfw forces one. When neither works, the constructor
// throws DisplayUnavailable, which callers report (the CLI) or skip on (tests).
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "lapknot/engine/snapshot.hpp"
#include "lapknot/viewer/camera.hpp"
#include "lapknot/viewer/renderer.hpp"

namespace lapknot::viewer {

struct DisplayUnavailable : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  // top row first, 4 bytes per pixel
  const std::uint8_t* pixel(int x, int y) const { return rgba.data() + (std::size_t(y) * width + x) * 4; }
};

class OffscreenContext {
 public:
  OffscreenContext();
  ~OffscreenContext();
  OffscreenContext(const OffscreenContext&) = delete;
  OffscreenContext& operator=(const OffscreenContext&) = delete;

  const std::string& backend() const { return backend_; }  // "egl-surfaceless" or "glfw-hidden"
  // Renders into a width x height framebuffer (kept and reused for the same size) and reads it back.
  Image render(const engine::Snapshot& snapshot, const CameraSpec& camera, int width, int height,
               const RenderOptions& options = {});
  // Binds the framebuffer of that size without drawing, for callers that draw with renderer().
  void bind_target(int width, int height);
  Image read_target() const;
  Renderer& renderer() { return *renderer_; }
  // Makes this context current on the calling thread (after another context was used).
  void make_current();

 private:
  struct Platform;
  std::unique_ptr<Platform> platform_;
  std::unique_ptr<Renderer> renderer_;
  std::string backend_;
  unsigned framebuffer_ = 0, colour_ = 0, depth_ = 0;
  int width_ = 0, height_ = 0;
};

// PNG files (8-bit RGBA). write_png throws lapknot::InputError naming the path when it cannot write;
// read_png throws it when the file is missing or not a PNG.
void write_png(const Image& image, const std::string& path);
Image read_png(const std::string& path);

// One picture of a snapshot, written to `path` (a fresh offscreen context each call: for many
// pictures keep an OffscreenContext).
void render_png(const engine::Snapshot& snapshot, const CameraSpec& camera, int width, int height,
                const std::string& path, const RenderOptions& options = {});

}  // namespace lapknot::viewer
