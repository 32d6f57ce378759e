# Tests for lapknot::hw: one file per source file, all in one executable.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_hw SOURCES ${sources} LIBS lapknot::hw nlohmann_json::nlohmann_json)
endif()
# Unity builds: test_guard.cpp and test_replay.cpp define file-local kDt, kCircle and temp_path()
# that other test files define too, so they are compiled alone.
set_source_files_properties(test_guard.cpp test_replay.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

# The OpenIGTLink peer built on Debian's libopenigtlink (issue 26): optional, so a machine without
# the package still builds; scripts/setup.sh installs it, so CI runs it.
add_subdirectory(igtl_peer)
