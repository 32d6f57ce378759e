#pragma once
// glfwInit/glfwTerminate are process-wide; the window and the offscreen fallback share one
// reference-counted session so that closing one does not pull GLFW from under the other.
#include <string>

namespace lapknot::viewer::detail {

// Returns false (and the reason in `why`) when GLFW cannot start, typically no display.
bool acquire_glfw(std::string& why);
void release_glfw();
// Hints for a GL 3.3 core, forward-compatible context.
void hint_core_profile();
std::string last_glfw_error();

}  // namespace lapknot::viewer::detail
