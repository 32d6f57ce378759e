# Tests for lapknot::common (header-only): the error tiers, the knot types and throw senses.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_common SOURCES ${sources} LIBS lapknot::common)
endif()
# test_assert_on.cpp and test_assert_off.cpp set LAPKNOT_ENABLE_ASSERTS before including error.hpp;
# in a unity batch the first file's setting would hold for the others, so they are compiled alone.
set_source_files_properties(test_assert_on.cpp test_assert_off.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
