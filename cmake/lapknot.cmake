# Shared build settings: warnings everywhere, optional sanitizers, and one helper per library.

# No -ffast-math and no -march=native: physics must give the same bits on every run of one build,
# and the binary must run on whichever machine CI lands on.
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

if(LAPKNOT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# lapknot_library(NAME [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Sources are NAME/src/*.cpp, public headers NAME/include/lapknot/NAME/*.hpp. The target is
# lapknot_NAME with alias lapknot::NAME.
function(lapknot_library name)
  cmake_parse_arguments(ARG "" "" "PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  if(sources)
    add_library(lapknot_${name} STATIC ${sources})
    target_include_directories(lapknot_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                               PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(lapknot_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  else()
    add_library(lapknot_${name} INTERFACE)
    target_include_directories(lapknot_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(lapknot_${name} INTERFACE ${ARG_PUBLIC_DEPS})
  endif()
  add_library(lapknot::${name} ALIAS lapknot_${name})
endfunction()

# lapknot_test(NAME SOURCES... LIBS ... [LABELS ...]): one GoogleTest executable, its tests
# discovered by ctest (with the labels, e.g. `slow`: `ctest -LE slow` leaves them out).
function(lapknot_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE LAPKNOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES ENVIRONMENT "LAPKNOT_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
                       LABELS "${ARG_LABELS}")
endfunction()
