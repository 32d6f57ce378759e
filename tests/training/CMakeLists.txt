# Tests for lapknot::training.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  lapknot_test(test_training SOURCES ${sources} LIBS lapknot::training nlohmann_json::nlohmann_json)
endif()
# Its files share file-local names (kRoot, fls(), temp_dir(), kSanitizerBuild): no unity build.
if(TARGET test_training)
  set_target_properties(test_training PROPERTIES UNITY_BUILD OFF)
endif()
