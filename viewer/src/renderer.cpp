#include "lapknot/viewer/renderer.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>

#include "gl.hpp"
#include "lapknot/viewer/hud.hpp"

namespace lapknot::viewer {
namespace {

const char* const kSceneVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec3 colour;
uniform mat4 view;
uniform mat4 projection;
out vec3 normal_view;
out vec3 position_view;
out vec3 base_colour;
void main() {
  vec4 p = view * vec4(position, 1.0);
  position_view = p.xyz;
  normal_view = mat3(view) * normal;  // view is a rigid motion: no inverse-transpose needed
  base_colour = colour;
  gl_Position = projection * p;
}
)";

// Phong: a headlight at the eye (what a laparoscope's own light does) and a weaker fill light from
// world "up", so tubes keep their roundness when seen end-on. Two-sided: the pad's inner faces and
// the slit quad may be seen from behind.
const char* const kSceneFragmentShader = R"(#version 330 core
in vec3 normal_view;
in vec3 position_view;
in vec3 base_colour;
uniform vec3 fill_direction_view;
out vec4 frag_colour;
void main() {
  vec3 n = normalize(normal_view);
  vec3 to_eye = normalize(-position_view);
  if (dot(n, to_eye) < 0.0) n = -n;
  float head = max(dot(n, to_eye), 0.0);
  float fill = max(dot(n, fill_direction_view), 0.0);
  vec3 half_vector = to_eye;  // light and eye coincide for the headlight
  float specular = pow(max(dot(n, half_vector), 0.0), 32.0);
  vec3 lit = base_colour * (0.22 + 0.65 * head + 0.25 * fill) + vec3(0.30) * specular;
  frag_colour = vec4(min(lit, vec3(1.0)), 1.0);
}
)";

const char* const kOverlayVertexShader = R"(#version 330 core
layout(location = 0) in vec2 position_px;
layout(location = 1) in vec2 uv;
layout(location = 2) in vec4 colour;
uniform vec2 viewport;
out vec2 atlas_uv;
out vec4 tint;
void main() {
  atlas_uv = uv;
  tint = colour;
  gl_Position = vec4(position_px.x / viewport.x * 2.0 - 1.0, 1.0 - position_px.y / viewport.y * 2.0, 0.0, 1.0);
}
)";

const char* const kOverlayFragmentShader = R"(#version 330 core
in vec2 atlas_uv;
in vec4 tint;
uniform sampler2D atlas;
out vec4 frag_colour;
void main() {
  frag_colour = vec4(tint.rgb, tint.a * texture(atlas, atlas_uv).r);
}
)";

// Throws with the driver's log when a shader or program reports failure; the object is deleted.
template <typename GetStatus, typename GetLog, typename Delete>
void demand_ok(GLuint object, GLenum status, GetStatus get_status, GetLog get_log, Delete destroy, const char* what) {
  GLint ok = 0;
  get_status(object, status, &ok);
  if (ok) return;
  char log[1024] = {};
  get_log(object, GLsizei(sizeof log), nullptr, log);
  destroy(object);
  throw std::runtime_error(std::string("viewer: ") + what + ": " + log);
}

GLuint compile(GLenum kind, const char* source) {
  const GLuint shader = glCreateShader(kind);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  demand_ok(shader, GL_COMPILE_STATUS, glGetShaderiv, glGetShaderInfoLog, glDeleteShader, "shader does not compile");
  return shader;
}

GLuint link(const char* vertex_source, const char* fragment_source) {
  const GLuint vs = compile(GL_VERTEX_SHADER, vertex_source), fs = compile(GL_FRAGMENT_SHADER, fragment_source);
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  demand_ok(program, GL_LINK_STATUS, glGetProgramiv, glGetProgramInfoLog, glDeleteProgram,
            "shader program does not link");
  return program;
}

// A vertex/index buffer pair that grows by half again when too small and is otherwise rewritten
// in place, so steady frames do not reallocate GPU memory.
struct StreamBuffer {
  GLuint buffer = 0;
  std::size_t capacity_bytes = 0;
  void upload(GLenum target, const void* data, std::size_t bytes) {
    glBindBuffer(target, buffer);
    if (bytes > capacity_bytes) {
      capacity_bytes = bytes + bytes / 2;
      glBufferData(target, GLsizeiptr(capacity_bytes), nullptr, GL_STREAM_DRAW);
    }
    if (bytes > 0) glBufferSubData(target, 0, GLsizeiptr(bytes), data);
  }
};

}  // namespace

struct Renderer::Gl {
  GLuint scene_program = 0, overlay_program = 0;
  GLuint scene_vao = 0, overlay_vao = 0, atlas = 0;
  StreamBuffer scene_vertices, scene_indices, overlay_buffer;
  GLint view_location = -1, projection_location = -1, fill_location = -1, viewport_location = -1;
};

Renderer::Renderer() : gl_(std::make_unique<Gl>()) {
  Gl& g = *gl_;
  g.scene_program = link(kSceneVertexShader, kSceneFragmentShader);
  g.overlay_program = link(kOverlayVertexShader, kOverlayFragmentShader);
  g.view_location = glGetUniformLocation(g.scene_program, "view");
  g.projection_location = glGetUniformLocation(g.scene_program, "projection");
  g.fill_location = glGetUniformLocation(g.scene_program, "fill_direction_view");
  g.viewport_location = glGetUniformLocation(g.overlay_program, "viewport");

  GLuint buffers[3];
  glGenBuffers(3, buffers);
  g.scene_vertices.buffer = buffers[0];
  g.scene_indices.buffer = buffers[1];
  g.overlay_buffer.buffer = buffers[2];

  glGenVertexArrays(1, &g.scene_vao);
  glBindVertexArray(g.scene_vao);
  glBindBuffer(GL_ARRAY_BUFFER, g.scene_vertices.buffer);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.scene_indices.buffer);
  const GLsizei stride = sizeof(MeshVertex);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(MeshVertex, position)));
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(MeshVertex, normal)));
  glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(MeshVertex, colour)));
  for (GLuint k = 0; k < 3; ++k) glEnableVertexAttribArray(k);

  glGenVertexArrays(1, &g.overlay_vao);
  glBindVertexArray(g.overlay_vao);
  glBindBuffer(GL_ARRAY_BUFFER, g.overlay_buffer.buffer);
  const GLsizei overlay_stride = 8 * sizeof(float);  // x, y, u, v, r, g, b, a
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, overlay_stride, nullptr);
  glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, overlay_stride, reinterpret_cast<void*>(2 * sizeof(float)));
  glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, overlay_stride, reinterpret_cast<void*>(4 * sizeof(float)));
  for (GLuint k = 0; k < 3; ++k) glEnableVertexAttribArray(k);
  glBindVertexArray(0);

  const auto texels = font_atlas();
  glGenTextures(1, &g.atlas);
  glBindTexture(GL_TEXTURE_2D, g.atlas);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, kAtlasWidth, kAtlasHeight, 0, GL_RED, GL_UNSIGNED_BYTE, texels.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
}

Renderer::~Renderer() {
  Gl& g = *gl_;
  GLuint buffers[3] = {g.scene_vertices.buffer, g.scene_indices.buffer, g.overlay_buffer.buffer};
  glDeleteBuffers(3, buffers);
  glDeleteVertexArrays(1, &g.scene_vao);
  glDeleteVertexArrays(1, &g.overlay_vao);
  glDeleteTextures(1, &g.atlas);
  glDeleteProgram(g.scene_program);
  glDeleteProgram(g.overlay_program);
}

void Renderer::draw(const engine::Snapshot& snapshot, const CameraSpec& camera, int width, int height,
                    const RenderOptions& options) {
  Gl& g = *gl_;
  glViewport(0, 0, width, height);
  glClearColor(options.background[0], options.background[1], options.background[2], 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

  build_scene_mesh(snapshot, mesh_, options.scene);
  if (!mesh_.indices.empty()) {
    glEnable(GL_DEPTH_TEST);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);  // open tube ends and the slit quad are visible from both sides
    glUseProgram(g.scene_program);
    const Eigen::Matrix4f view = view_matrix(camera);
    const Eigen::Matrix4f projection = projection_matrix(camera, double(width) / std::max(height, 1));
    glUniformMatrix4fv(g.view_location, 1, GL_FALSE, view.data());
    glUniformMatrix4fv(g.projection_location, 1, GL_FALSE, projection.data());
    const Eigen::Vector3f fill = (view.topLeftCorner<3, 3>() * Eigen::Vector3f(0.3f, -0.4f, 1.0f)).normalized();
    glUniform3f(g.fill_location, fill.x(), fill.y(), fill.z());
    glBindVertexArray(g.scene_vao);
    g.scene_vertices.upload(GL_ARRAY_BUFFER, mesh_.vertices.data(), mesh_.vertices.size() * sizeof(MeshVertex));
    g.scene_indices.upload(GL_ELEMENT_ARRAY_BUFFER, mesh_.indices.data(),
                           mesh_.indices.size() * sizeof(std::uint32_t));
    glDrawElements(GL_TRIANGLES, GLsizei(mesh_.indices.size()), GL_UNSIGNED_INT, nullptr);
    glBindVertexArray(0);
  }
  if (options.hud) {
    layout_hud(snapshot, width, height, hud_, quads_);
    draw_overlay(quads_, width, height);
  }
}

void Renderer::draw_overlay(const std::vector<OverlayQuad>& quads, int width, int height) {
  if (quads.empty()) return;
  Gl& g = *gl_;
  overlay_vertices_.clear();
  for (const OverlayQuad& q : quads) {
    // Two triangles per quad, six vertices of (x, y, u, v, r, g, b, a).
    const float corners[6][4] = {{q.x0, q.y0, q.u0, q.v0}, {q.x1, q.y0, q.u1, q.v0}, {q.x1, q.y1, q.u1, q.v1},
                                 {q.x0, q.y0, q.u0, q.v0}, {q.x1, q.y1, q.u1, q.v1}, {q.x0, q.y1, q.u0, q.v1}};
    for (const auto& c : corners) overlay_vertices_.insert(overlay_vertices_.end(), {c[0], c[1], c[2], c[3], q.r, q.g, q.b, q.a});
  }
  glViewport(0, 0, width, height);
  glDisable(GL_DEPTH_TEST);
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glUseProgram(g.overlay_program);
  glUniform2f(g.viewport_location, float(width), float(height));
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, g.atlas);
  glBindVertexArray(g.overlay_vao);
  g.overlay_buffer.upload(GL_ARRAY_BUFFER, overlay_vertices_.data(), overlay_vertices_.size() * sizeof(float));
  glDrawArrays(GL_TRIANGLES, 0, GLsizei(overlay_vertices_.size() / 8));
  glBindVertexArray(0);
  glDisable(GL_BLEND);
}

std::vector<std::uint8_t> read_framebuffer_rgba(int width, int height) {
  std::vector<std::uint8_t> bottom_up(std::size_t(width) * height * 4), top_down(bottom_up.size());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, bottom_up.data());
  const std::size_t row = std::size_t(width) * 4;
  for (int y = 0; y < height; ++y)
    std::memcpy(top_down.data() + std::size_t(y) * row, bottom_up.data() + std::size_t(height - 1 - y) * row, row);
  return top_down;
}

}  // namespace lapknot::viewer
