# viewer: the 3-D view of a Snapshot (live GLFW window, offscreen PNG). Reads engine's Snapshot
# types; nothing below engine knows it exists. GL, EGL, GLFW and libpng stay private: the public
# headers only mention Eigen, engine and hw types.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(glfw3 3.3 REQUIRED)
find_package(PNG REQUIRED)
lapknot_library(viewer PUBLIC_DEPS lapknot::engine lapknot::hw
                       PRIVATE_DEPS OpenGL::OpenGL OpenGL::EGL glfw PNG::PNG)
# GL 3.3 core entry points are called directly: glvnd's libOpenGL exports them and dispatches to
# whichever context (GLX through GLFW, or EGL) is current, so no loader library is needed.
target_compile_definitions(lapknot_viewer PRIVATE GL_GLEXT_PROTOTYPES GLFW_INCLUDE_NONE)
# Unity builds: renderer.cpp's Gl holds types from its anonymous namespace, which GCC accepts only
# in the main file (-Wsubobject-linkage), so it keeps a TU of its own.
set_source_files_properties(src/renderer.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
