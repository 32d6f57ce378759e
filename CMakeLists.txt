cmake_minimum_required(VERSION 3.25)
project(lapknot VERSION 0.1.0 LANGUAGES CXX)

# One library per top-level folder (cmake/lapknot.cmake), each linking only libraries below it; the
# link graph, drawn, and what each library owns and must not do: docs/architecture.md. That picture
# is generated from these targets (tools/layout.sh) and checked by ctest (layout.diagram_matches_cmake).
# physics knows nothing of devices, JSON, SQLite or graphics.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(LAPKNOT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LAPKNOT_BENCHMARKS "Build the Google Benchmark targets" ON)
option(LAPKNOT_WITH_XITACT "Build the Xitact IHP driver (needs the vendor SDK)" OFF)
# A unity build compiles each target as a few batches of its .cpp files, so the Eigen, JSON and
# GoogleTest headers are parsed once per batch instead of once per file: a clean build takes about
# half the CPU time. The Makefile (and so CI) turns it on; it stays off by default because an
# incremental build then recompiles a whole batch for one edited file. In a batch, file-local
# names (anonymous namespaces, statics) of different .cpp files meet: a clash is fixed by a
# rename or by marking the file SKIP_UNITY_BUILD_INCLUSION next to its target (see physics/).
option(LAPKNOT_UNITY_BUILD "Compile each target in batches of source files (faster clean builds)" OFF)
if(LAPKNOT_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
endif()

include(cmake/lapknot.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)  # libpq only (Debian libpq-dev)
find_package(fcl REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)  # cpp-httplib and libsodium (web/)

add_subdirectory(common)
add_subdirectory(physics)
add_subdirectory(hw)
add_subdirectory(topology)
add_subdirectory(assess)
add_subdirectory(engine)
add_subdirectory(study)
add_subdirectory(viewer)
add_subdirectory(curriculum)
add_subdirectory(db)
add_subdirectory(web)
add_subdirectory(training)
add_subdirectory(apps)

enable_testing()
find_package(GTest REQUIRED)
add_subdirectory(tests)

if(LAPKNOT_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
