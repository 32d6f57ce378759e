# Tests for lapknot::physics: one file per source file, all in one executable.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_physics SOURCES ${sources} LIBS lapknot::physics nlohmann_json::nlohmann_json)
endif()
