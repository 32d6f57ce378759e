# Tests for lapknot::viewer, in two executables:
#   test_viewer     GL-free (meshes, camera, font, HUD layout, input): every sanitizer check on.
#   test_viewer_gl  needs an OpenGL context: starts its own Xvfb (display.hpp) or uses EGL
#                   surfaceless, and skips only when no context can be made at all.
# Mesa's software rasteriser (llvmpipe and its LLVM JIT, X11/xcb) keeps process-lifetime
# allocations that LeakSanitizer reports at exit. By then the driver is unloaded, so its frames
# symbolise as "<unknown module>" or as whatever library now sits at that address, and no
# suppression file can name them reliably. Leak detection is therefore off for test_viewer_gl
# only (ASan's memory-error checks and UBSan stay on); our own code's leaks are still caught by
# test_viewer and by the GL-free parts of the library that both executables share.
set(gl_tests ${CMAKE_CURRENT_SOURCE_DIR}/test_renderer.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_offscreen.cpp
             ${CMAKE_CURRENT_SOURCE_DIR}/test_window.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_screenshots.cpp)
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM sources ${gl_tests} ${CMAKE_CURRENT_SOURCE_DIR}/test_live_hud.cpp)

# The live `run --view` HUD as the session fills it (issue 26.3), GL-free: sessions, hence training
# and the app's pictures.hpp.
lapknot_test(test_live_hud SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_live_hud.cpp
             LIBS lapknot::viewer lapknot::training lapknot::curriculum)
target_include_directories(test_live_hud PRIVATE ${PROJECT_SOURCE_DIR}/apps/lapknot)

lapknot_test(test_viewer SOURCES ${sources} LIBS lapknot::viewer)

add_executable(test_viewer_gl ${gl_tests})
# The screenshots (test_screenshots.cpp) come from a simulated attempt filled in as `lapknot view`
# fills it (apps/lapknot/pictures.hpp), hence training, curriculum and that header's folder.
target_link_libraries(test_viewer_gl PRIVATE lapknot::viewer lapknot::physics lapknot::training lapknot::curriculum
                                             GTest::gtest GTest::gtest_main)
target_include_directories(test_viewer_gl PRIVATE ${PROJECT_SOURCE_DIR}/apps/lapknot)
target_compile_definitions(test_viewer_gl PRIVATE LAPKNOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The screenshots share one simulated attempt (test_screenshots.cpp, attempt()): one ctest test, so
# it is tied once.
lapknot_discover_tests(test_viewer_gl ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1"
                       TOGETHER Screenshots.OfOneSimulatedAttempt "Screenshots.*")
