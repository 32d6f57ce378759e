# Tests for lapknot::viewer. The GL tests start their own Xvfb (tests/viewer/display.hpp) or use
# EGL's surfaceless platform, and skip only when no display can be made at all.
#
# Mesa's software rasteriser (llvmpipe, its LLVM JIT) keeps process-lifetime allocations that
# LeakSanitizer reports as leaks at exit; they are the driver's, not ours, and are suppressed by
# module in lsan.supp (ASan's own checks stay on). LSAN_OPTIONS is set per test, so the global
# ASAN_OPTIONS of `make test-asan` is untouched.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  add_executable(test_viewer ${sources})
  target_link_libraries(test_viewer PRIVATE lapknot::viewer lapknot::physics GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_viewer PRIVATE LAPKNOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_viewer DISCOVERY_TIMEOUT 120
    PROPERTIES ENVIRONMENT "LAPKNOT_SOURCE_DIR=${PROJECT_SOURCE_DIR};LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0")
endif()
