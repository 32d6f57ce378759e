# Google Benchmark targets: one executable, lapknot_bench, with a source per area.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(bench_sources)
  add_executable(lapknot_bench ${bench_sources})
  target_link_libraries(lapknot_bench PRIVATE lapknot::physics lapknot::topology lapknot::assess lapknot::engine
                                              lapknot::hw lapknot::training lapknot::db benchmark::benchmark
                                              benchmark::benchmark_main)
  target_compile_definitions(lapknot_bench PRIVATE LAPKNOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Benchmark files share helper names (scene builders, fixtures) and take ten seconds to compile:
  # not worth batching.
  set_target_properties(lapknot_bench PROPERTIES UNITY_BUILD OFF)
endif()
# The deformable pad's step alone (physics only), so it builds without the other libraries.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_pad_fem.cpp)
  add_executable(lapknot_bench_pad bench_pad_fem.cpp)
  target_link_libraries(lapknot_bench_pad PRIVATE lapknot::physics benchmark::benchmark benchmark::benchmark_main)
endif()
