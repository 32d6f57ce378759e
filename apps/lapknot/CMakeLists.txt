# The lapknot command. Each subcommand lives in its own cmd_*.cpp and registers itself.
file(GLOB command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(lapknot ${command_sources})
target_link_libraries(lapknot PRIVATE lapknot::training lapknot::engine lapknot::assess lapknot::curriculum lapknot::db
                                      lapknot::physics lapknot::hw lapknot::viewer lapknot::common nlohmann_json::nlohmann_json)
target_compile_definitions(lapknot PRIVATE LAPKNOT_VERSION="${PROJECT_VERSION}"
                                           LAPKNOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
