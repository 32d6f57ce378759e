# Tests for lapknot::study: the study on its reduced (CI) grid.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_study SOURCES ${sources} LIBS lapknot::study)
endif()
