# Tests for lapknot::physics: one file per source file, all in one executable.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  # Extreme.TenfoldNodeCountInAKnot: 1,200 nodes, 2.5 s in Release but about 60 s under the
  # sanitizers, for the code the other Extreme knot tests (120 nodes) take through them.
  lapknot_test(test_physics SOURCES ${sources} LIBS lapknot::physics nlohmann_json::nlohmann_json
               LONG_PHYSICS Extreme.TenfoldNodeCountInAKnot)
endif()
# Unity builds: test_environment.cpp has its own nylon() and pin() helpers, which would meet the
# ones of physics_scenes.hpp that the other files use, and alloc_counter.cpp must stay alone so the
# compiler never sees its malloc/free paired against new/delete (-Wmismatched-new-delete).
set_source_files_properties(test_environment.cpp alloc_counter.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
