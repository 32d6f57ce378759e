# Tests for lapknot::db: one file per source file, all in one executable.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_db SOURCES ${sources} LIBS lapknot::db nlohmann_json::nlohmann_json)
endif()
