# Tests for lapknot::topology: one file per source file, all in one executable. engine only for
# the tracker-on-physics test (a scene's thread tied and tracked step by step).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  # The physics tests' allocation counter (it replaces operator new for the whole executable): the
  # crossing tracker's no-allocation test reads it. Alone in its unity batch, as in tests/physics.
  set_source_files_properties(${PROJECT_SOURCE_DIR}/tests/physics/alloc_counter.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
  lapknot_test(test_topology SOURCES ${sources} ${PROJECT_SOURCE_DIR}/tests/physics/alloc_counter.cpp
               LIBS lapknot::topology lapknot::engine nlohmann_json::nlohmann_json)
endif()
