# Tests for lapknot::physics: one file per source file, all in one executable.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  # long-physics (left out of the sanitizer run; seconds there, and what takes the same code through
  # the sanitizers): Extreme.TenfoldNodeCountInAKnot (61 s; 1,200 nodes, where the other Extreme
  # knot tests pull 120), Simulator.RealNylonAtOneMillisecondForTenSeconds (21 s; 10,000 steps of
  # the terms Simulator.StableAtTwoMilliseconds and the other hanging threads step),
  # SelfFriction.AnOverhandWhoseLoopCannotReachAFreeTipTightensWithFriction (31 s; the friction of
  # SelfFriction.ADrapeOverAPinnedPart..., SlidingSlows... and TheDrapeHolds..., 30 s there).
  lapknot_test(test_physics SOURCES ${sources} LIBS lapknot::physics nlohmann_json::nlohmann_json
               LONG_PHYSICS Extreme.TenfoldNodeCountInAKnot Simulator.RealNylonAtOneMillisecondForTenSeconds
                            SelfFriction.AnOverhandWhoseLoopCannotReachAFreeTipTightensWithFriction)
endif()
# Unity builds: test_environment.cpp has its own nylon() and pin() helpers, which would meet the
# ones of physics_scenes.hpp that the other files use, and alloc_counter.cpp must stay alone so the
# compiler never sees its malloc/free paired against new/delete (-Wmismatched-new-delete).
set_source_files_properties(test_environment.cpp alloc_counter.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
