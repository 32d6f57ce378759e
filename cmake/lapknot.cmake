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

# lapknot_test(NAME SOURCES... LIBS ... [LABELS ...] [COST SECONDS] [TOGETHER ...] [SLOW ...]
#              [LONG_PHYSICS ...]):
# one GoogleTest executable, its tests discovered by ctest as lapknot_discover_tests does.
function(lapknot_test name)
  cmake_parse_arguments(ARG "" "COST" "SOURCES;LIBS;LABELS;TOGETHER;SLOW;LONG_PHYSICS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE LAPKNOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  lapknot_discover_tests(${name} ENVIRONMENT "LAPKNOT_SOURCE_DIR=${PROJECT_SOURCE_DIR}" COST "${ARG_COST}"
                         LABELS ${ARG_LABELS} TOGETHER ${ARG_TOGETHER} SLOW ${ARG_SLOW} LONG_PHYSICS ${ARG_LONG_PHYSICS})
endfunction()

# lapknot_discover_tests(TARGET [ENVIRONMENT VAR=VALUE] [LABELS ...] [COST SECONDS]
#                        [TOGETHER CTEST_NAME FILTER ...] [SLOW CTEST_NAME ...] [LONG_PHYSICS CTEST_NAME ...]):
# the GoogleTest executable's tests, one ctest test each, with the labels (e.g. `slow`: `ctest -LE
# slow` leaves them out).
#   ENVIRONMENT one variable (gtest_discover_tests would split a list).
#   COST       the seconds a test takes, so that a fresh clone's ctest -j (no timing data yet)
#              starts the long ones first and both cores stay busy to the end.
#   TOGETHER   pairs of a ctest name and a gtest filter: the tests that filter selects run as that
#              one ctest test, in one process, so an expensive session they share (a function-local
#              static) runs once; they are left out of the discovered tests.
#   SLOW       ctest names (discovered or TOGETHER) also labelled `slow`, in an executable whose other
#              tests are not.
#   LONG_PHYSICS ctest names (discovered or TOGETHER) labelled `long-physics`: long whole-physics
#              runs whose code shorter tests already take through the sanitizers; the sanitizer run
#              (make test-asan) leaves them out.
#   A SLOW or LONG_PHYSICS name that no longer exists among the built executable's tests fails ctest.
function(lapknot_discover_tests name)
  cmake_parse_arguments(ARG "" "COST" "ENVIRONMENT;LABELS;TOGETHER;SLOW;LONG_PHYSICS" ${ARGN})
  # LABELS last: gtest_discover_tests flattens the list, and an empty LABELS must not swallow COST.
  set(properties "")
  if(ARG_ENVIRONMENT)
    list(APPEND properties ENVIRONMENT "${ARG_ENVIRONMENT}")
  endif()
  if(ARG_COST)
    list(APPEND properties COST ${ARG_COST})
  endif()
  list(APPEND properties LABELS "${ARG_LABELS}")
  set(together_names "")
  set(together_filters "")
  while(ARG_TOGETHER)
    list(POP_FRONT ARG_TOGETHER together_name together_filter)
    if(NOT together_filter)
      message(FATAL_ERROR "lapknot_discover_tests(${name}): TOGETHER ${together_name} has no gtest filter")
    endif()
    add_test(NAME ${together_name} COMMAND ${name} --gtest_filter=${together_filter})
    foreach(property ENVIRONMENT COST LABELS)
      if(ARG_${property})
        set_tests_properties(${together_name} PROPERTIES ${property} "${ARG_${property}}")
      endif()
    endforeach()
    list(APPEND together_names ${together_name})
    string(APPEND together_filters ":${together_filter}")
  endwhile()
  if(together_filters)
    string(SUBSTRING "${together_filters}" 1 -1 together_filters)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 TEST_FILTER "-${together_filters}" PROPERTIES ${properties})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES ${properties})
  endif()
  # A discovered test's LABELS can hold one label only when passed through gtest_discover_tests (it
  # flattens the list into the property list), so a script that ctest runs after the discovered
  # tests are added labels the slow and long-physics ones.
  set(script "")
  set(named ${ARG_SLOW} ${ARG_LONG_PHYSICS})
  list(REMOVE_DUPLICATES named)
  foreach(test ${named})
    set(labels ${ARG_LABELS})
    if(test IN_LIST ARG_SLOW)
      list(APPEND labels slow)
    endif()
    if(test IN_LIST ARG_LONG_PHYSICS)
      list(APPEND labels long-physics)
    endif()
    if(test IN_LIST together_names)
      set_tests_properties(${test} PROPERTIES LABELS "${labels}")
    else()
      # ${name}_TESTS is set once the executable is built and its tests discovered.
      string(APPEND script "if(DEFINED ${name}_TESTS)\n"
                           "  list(FIND ${name}_TESTS [==[${test}]==] index)\n"
                           "  if(index EQUAL -1)\n"
                           "    message(FATAL_ERROR [==[${name}: no test ${test} to label ${labels} (tests/*/CMakeLists.txt)]==])\n"
                           "  endif()\n"
                           "  set_tests_properties([==[${test}]==] PROPERTIES LABELS [==[${labels}]==])\n"
                           "endif()\n")
    endif()
  endforeach()
  if(named)
    set(script_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
    file(WRITE ${script_file} "${script}")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script_file})
  endif()
endfunction()
