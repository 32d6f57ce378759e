# Tests for lapknot::assess: one file per source file, all in one executable.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_assess SOURCES ${sources} LIBS lapknot::assess nlohmann_json::nlohmann_json)
endif()
