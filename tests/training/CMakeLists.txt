# Tests for lapknot::training.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_training SOURCES ${sources} LIBS lapknot::training nlohmann_json::nlohmann_json)
endif()
