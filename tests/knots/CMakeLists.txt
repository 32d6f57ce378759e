# Knots in the physics (issue 30): threads tied into knots and pulled into their jam, checked by the
# knot classifier of assess/ and by a pass-through check independent of the simulator's own. The
# jam matrix (45 whole pulls, one per ctest test, about 3 minutes of CPU in Release) is its own
# executable, labelled slow.
lapknot_test(test_knots SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_jam.cpp LIBS lapknot::engine lapknot::topology)
lapknot_test(test_knots_jam_matrix SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_jam_matrix.cpp LIBS lapknot::topology
             LABELS slow)
