# One test folder per library; each holds its own CMakeLists.txt (tests mirror source files).
include(GoogleTest)
file(GLOB test_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${test_dirs})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The layout picture in docs/architecture.md against CMake's link graph: tools/layout.sh configures
# the tree into a scratch folder (a few seconds, nothing built) and diffs the two.
add_test(NAME layout.diagram_matches_cmake
         COMMAND bash ${PROJECT_SOURCE_DIR}/tools/layout.sh --check ${PROJECT_SOURCE_DIR}/docs/architecture.md)
# No function of a library or program over 80 lines (issue 27; tools/function_lengths.sh, ctags).
add_test(NAME layout.functions_within_80_lines COMMAND bash ${PROJECT_SOURCE_DIR}/tools/function_lengths.sh --check 80)
