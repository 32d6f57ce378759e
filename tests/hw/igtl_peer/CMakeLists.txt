# lapknot's OpenIGTLink device against a peer written with Debian's libopenigtlink (libopenigtlink-dev,
# 1.11): the library's own messages in, the library's own parser for the forces that come back.
# Not in the sanitizer build: the library is Debian's, built without ASan, and LeakSanitizer would
# judge its allocations; lapknot's side of the protocol runs under the sanitizers in tests/hw
# (test_igtl.cpp, against lapknot's own encoder).
if(LAPKNOT_SANITIZE)
  return()
endif()
find_package(OpenIGTLink QUIET CONFIG)
find_library(OPENIGTLINK_LIBRARY NAMES OpenIGTLink HINTS ${OpenIGTLink_LIBRARY_DIRS})
if(NOT OpenIGTLink_FOUND OR NOT OPENIGTLINK_LIBRARY)
  message(STATUS "OpenIGTLink library not found: the IgtlPeer tests are not built "
                 "(apt-get install libopenigtlink-dev, as scripts/setup.sh does)")
  return()
endif()
message(STATUS "OpenIGTLink ${OpenIGTLink_VERSION_MAJOR}.${OpenIGTLink_VERSION_MINOR}: ${OPENIGTLINK_LIBRARY}")
lapknot_test(test_igtl_peer SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_igtl_peer.cpp LIBS lapknot::hw)
# SYSTEM: the library's headers are not held to lapknot's warnings.
target_include_directories(test_igtl_peer SYSTEM PRIVATE ${OpenIGTLink_INCLUDE_DIRS})
target_link_libraries(test_igtl_peer PRIVATE ${OPENIGTLINK_LIBRARY})
