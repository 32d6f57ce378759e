# Tests for lapknot::curriculum: one file per source file, all in one executable.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_curriculum SOURCES ${sources} LIBS lapknot::curriculum nlohmann_json::nlohmann_json)
endif()
