# Tests for the deformable pad (physics/src/pad_fem.cpp): an executable of their own, so they build
# without the rest of test_physics.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_tissue SOURCES ${sources} LIBS lapknot::physics)
endif()
