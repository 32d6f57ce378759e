#pragma once
// Draws a Snapshot with OpenGL 3.3 core into whatever framebuffer is bound: the scene (one
// interleaved mesh, Phong lighting from a headlight at the scope plus a fill light from above) and
// then the heads-up display (one batch of textured quads from the bitmap font atlas).
//
// Needs a current GL 3.3 core context for its whole life (the window or the offscreen context
// owns one). GPU buffers grow geometrically and are reused, and the CPU mesh and quad vectors keep
// their capacity, so a steady scene allocates nothing per frame after warm-up.
#include <cstdint>
#include <memory>
#include <vector>

#include "lapknot/engine/snapshot.hpp"
#include "lapknot/viewer/camera.hpp"
#include "lapknot/viewer/font.hpp"
#include "lapknot/viewer/hud.hpp"
#include "lapknot/viewer/scene_mesh.hpp"

namespace lapknot::viewer {

struct RenderOptions {
  bool hud = true;
  float background[3] = {0.10f, 0.04f, 0.04f};  // dark red-brown, like the inside of the abdomen
  SceneMeshOptions scene;
};

class Renderer {
 public:
  Renderer();  // throws std::runtime_error when shaders fail to compile (no usable GL 3.3)
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Clears the bound framebuffer's width x height viewport and draws the snapshot.
  void draw(const engine::Snapshot& snapshot, const CameraSpec& camera, int width, int height,
            const RenderOptions& options = {});
  // Only the overlay: text and rectangles over whatever is drawn (used for tests and menus).
  void draw_overlay(const std::vector<OverlayQuad>& quads, int width, int height);

  const Mesh& last_mesh() const { return mesh_; }
  const HudLayout& last_hud() const { return hud_; }

 private:
  struct Gl;
  std::unique_ptr<Gl> gl_;
  Mesh mesh_;
  HudLayout hud_;
  std::vector<OverlayQuad> quads_;
  std::vector<float> overlay_vertices_;
};

// The RGBA8 pixels of the bound framebuffer's width x height area, top row first (glReadPixels
// reads bottom-up; rows are flipped so the buffer matches an image file).
std::vector<std::uint8_t> read_framebuffer_rgba(int width, int height);

}  // namespace lapknot::viewer
