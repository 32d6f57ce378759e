# Tests for lapknot::engine: one file per source file, all in one executable.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(sources)
  # The three Study tests that read test_study.cpp's quick_result() are one ctest test, so the study
  # runs once (25 s a run under the sanitizers).
  lapknot_test(test_engine SOURCES ${sources} LIBS lapknot::engine nlohmann_json::nlohmann_json
               TOGETHER Study.OneQuickStudyReadThreeWays
                        "Study.EulerTypeMethodsAreFirstOrderOnTheSmoothScene:Study.ExplicitSchemeIsFarMoreAccurateButDearerThanTheImplicitAtHapticRate:Study.ResultFilesParseBackAndDescribeEveryRun")
endif()
