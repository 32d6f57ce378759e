# The lapknot command. Each subcommand lives in its own cmd_*.cpp and registers itself.
file(GLOB command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(lapknot ${command_sources})
target_link_libraries(lapknot PRIVATE lapknot::training lapknot::engine lapknot::study lapknot::topology lapknot::assess lapknot::curriculum lapknot::db lapknot::web
                                      lapknot::physics lapknot::hw lapknot::viewer lapknot::common nlohmann_json::nlohmann_json)
target_compile_definitions(lapknot PRIVATE LAPKNOT_VERSION="${PROJECT_VERSION}"
                                           LAPKNOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Every cmd_*.cpp names its file-local pieces alike (registrar, run, kHelp, kUsage), which is the
# point of the pattern; each keeps them in its own namespace (lapknot::cli::NAME_command), so that
# a unity build, which batches the files, does not see them clash.
# No test runs the program under the sanitizers (tests/apps returns there), so the sanitizer build
# does not compile it; its code is compiled (with warnings) by the normal build and its libraries
# run under ASan through the unit tests.
if(LAPKNOT_SANITIZE)
  set_target_properties(lapknot PROPERTIES EXCLUDE_FROM_ALL ON)
endif()
