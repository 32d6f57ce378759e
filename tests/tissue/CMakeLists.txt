# Tests for the deformable pad (physics/src/pad_fem.cpp): an executable of their own, so they build
# without the rest of test_physics (and the scene hook, engine/src/scene_pad_fem.cpp).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_tissue SOURCES ${sources} LIBS lapknot::physics lapknot::engine nlohmann_json::nlohmann_json)
endif()
