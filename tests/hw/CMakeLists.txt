# Tests for lapknot::hw: one file per source file, all in one executable.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_hw SOURCES ${sources} LIBS lapknot::hw nlohmann_json::nlohmann_json)
endif()
