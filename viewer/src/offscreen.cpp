#include "lapknot/viewer/offscreen.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLFW/glfw3.h>
#include <png.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "gl.hpp"
#include "glfw_session.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::viewer {

struct OffscreenContext::Platform {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  GLFWwindow* window = nullptr;
  bool glfw_acquired = false;

  ~Platform() {
    if (context != EGL_NO_CONTEXT) {
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(display, context);
    }
    // No eglTerminate: the surfaceless display is one per process, shared by every offscreen
    // context, and terminating it would pull it from under another live context.
    if (window) glfwDestroyWindow(window);
    if (glfw_acquired) detail::release_glfw();
  }

  // Mesa's surfaceless platform: a context with no window system at all, drawing only into FBOs.
  bool try_egl(std::string& why) {
    const char* client_extensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!client_extensions || !std::strstr(client_extensions, "EGL_MESA_platform_surfaceless")) {
      why = "EGL has no surfaceless platform";
      return false;
    }
    auto get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (!get_platform_display) {
      why = "EGL lacks eglGetPlatformDisplayEXT";
      return false;
    }
    display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    EGLint major = 0, minor = 0;
    if (display == EGL_NO_DISPLAY || !eglInitialize(display, &major, &minor)) {
      display = EGL_NO_DISPLAY;
      why = "EGL surfaceless display does not initialise";
      return false;
    }
    if (!eglBindAPI(EGL_OPENGL_API)) {
      why = "EGL cannot bind desktop OpenGL";
      return false;
    }
    const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint count = 0;
    if (!eglChooseConfig(display, config_attributes, &config, 1, &count) || count < 1) config = nullptr;
    const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                         EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                         EGL_NONE};
    context = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attributes);
    if (context == EGL_NO_CONTEXT) {
      why = "EGL cannot create a GL 3.3 core context";
      return false;
    }
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
      why = "EGL cannot make a surfaceless context current";
      return false;
    }
    return true;
  }

  bool try_glfw(std::string& why) {
    if (!detail::acquire_glfw(why)) return false;
    glfw_acquired = true;
    detail::hint_core_profile();
    glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
    window = glfwCreateWindow(64, 64, "lapknot offscreen", nullptr, nullptr);
    if (!window) {
      why = "GLFW cannot create a hidden GL 3.3 window: " + detail::last_glfw_error();
      return false;
    }
    glfwMakeContextCurrent(window);
    return true;
  }

  void make_current() {
    if (context != EGL_NO_CONTEXT) eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context);
    if (window) glfwMakeContextCurrent(window);
  }
};

OffscreenContext::OffscreenContext() {
  const char* forced = std::getenv("LAPKNOT_VIEWER_BACKEND");
  const std::string choice = forced ? forced : "";
  std::string egl_why = "not tried", glfw_why = "not tried";
  auto attempt_egl = [&] {
    platform_ = std::make_unique<Platform>();
    if (platform_->try_egl(egl_why)) return backend_ = "egl-surfaceless", true;
    platform_.reset();
    return false;
  };
  auto attempt_glfw = [&] {
    platform_ = std::make_unique<Platform>();
    if (platform_->try_glfw(glfw_why)) return backend_ = "glfw-hidden", true;
    platform_.reset();
    return false;
  };
  const bool ok = choice == "glfw" ? attempt_glfw() : choice == "egl" ? attempt_egl() : (attempt_egl() || attempt_glfw());
  if (!ok)
    throw DisplayUnavailable("no OpenGL 3.3 context for offscreen rendering (EGL: " + egl_why +
                             "; GLFW: " + glfw_why + ")");
  renderer_ = std::make_unique<Renderer>();
}

OffscreenContext::~OffscreenContext() {
  platform_->make_current();
  renderer_.reset();
  if (framebuffer_) {
    glDeleteFramebuffers(1, &framebuffer_);
    glDeleteRenderbuffers(1, &colour_);
    glDeleteRenderbuffers(1, &depth_);
  }
}

void OffscreenContext::make_current() { platform_->make_current(); }

void OffscreenContext::bind_target(int width, int height) {
  if (width < 1 || height < 1) throw std::invalid_argument("offscreen target needs a positive size");
  if (!framebuffer_) {
    glGenFramebuffers(1, &framebuffer_);
    glGenRenderbuffers(1, &colour_);
    glGenRenderbuffers(1, &depth_);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  if (width != width_ || height != height_) {
    glBindRenderbuffer(GL_RENDERBUFFER, colour_);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glBindRenderbuffer(GL_RENDERBUFFER, depth_);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw DisplayUnavailable("offscreen framebuffer of " + std::to_string(width) + "x" + std::to_string(height) +
                               " is incomplete (too large for this GL?)");
    width_ = width;
    height_ = height;
  }
}

Image OffscreenContext::read_target() const {
  Image image;
  image.width = width_;
  image.height = height_;
  glFinish();
  image.rgba = read_framebuffer_rgba(width_, height_);
  return image;
}

Image OffscreenContext::render(const engine::Snapshot& snapshot, const CameraSpec& camera, int width, int height,
                               const RenderOptions& options) {
  bind_target(width, height);
  renderer_->draw(snapshot, camera, width, height, options);
  return read_target();
}

void write_png(const Image& image, const std::string& path) {
  FILE* file = std::fopen(path.c_str(), "wb");
  if (!file) throw InputError(path, "", "cannot open the PNG file for writing");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(file);
    throw InputError(path, "", "cannot write the PNG file (disk full or not writable?)");
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, png_uint_32(image.width), png_uint_32(image.height), 8, PNG_COLOR_TYPE_RGBA,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < image.height; ++y)
    png_write_row(png, const_cast<png_bytep>(image.rgba.data() + std::size_t(y) * image.width * 4));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fclose(file) != 0) throw InputError(path, "", "cannot finish writing the PNG file");
}

Image read_png(const std::string& path) {
  png_image decoder;
  std::memset(&decoder, 0, sizeof decoder);
  decoder.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&decoder, path.c_str()))
    throw InputError(path, "", std::string("not a readable PNG file: ") + decoder.message);
  decoder.format = PNG_FORMAT_RGBA;
  Image image;
  image.width = int(decoder.width);
  image.height = int(decoder.height);
  image.rgba.resize(PNG_IMAGE_SIZE(decoder));
  if (!png_image_finish_read(&decoder, nullptr, image.rgba.data(), 0, nullptr)) {
    png_image_free(&decoder);
    throw InputError(path, "", std::string("corrupt PNG file: ") + decoder.message);
  }
  return image;
}

void render_png(const engine::Snapshot& snapshot, const CameraSpec& camera, int width, int height,
                const std::string& path, const RenderOptions& options) {
  OffscreenContext context;
  write_png(context.render(snapshot, camera, width, height, options), path);
}

}  // namespace lapknot::viewer
