#include "glfw_session.hpp"

#include <GLFW/glfw3.h>

#include <mutex>

namespace lapknot::viewer::detail {
namespace {

std::mutex session_mutex;
int session_users = 0;
std::string last_error;

void remember_error(int code, const char* description) {
  last_error = std::string(description ? description : "unknown") + " (GLFW error " + std::to_string(code) + ")";
}

}  // namespace

bool acquire_glfw(std::string& why) {
  std::lock_guard lock(session_mutex);
  if (session_users > 0) {
    ++session_users;
    return true;
  }
  glfwSetErrorCallback(remember_error);
  if (!glfwInit()) {
    why = "GLFW cannot start: " + last_error;
    return false;
  }
  ++session_users;
  return true;
}

void release_glfw() {
  std::lock_guard lock(session_mutex);
  if (session_users > 0 && --session_users == 0) glfwTerminate();
}

void hint_core_profile() {
  glfwDefaultWindowHints();
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
}

std::string last_glfw_error() { return last_error; }

}  // namespace lapknot::viewer::detail
