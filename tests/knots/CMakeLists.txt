# Knots in the physics (issue 30): threads tied into knots and pulled into their jam, checked by the
# knot classifier of assess/ and by a pass-through check independent of the simulator's own. The
# jam matrix (45 whole pulls, one per ctest test, about 3 minutes of CPU in Release) is its own
# executable, labelled slow.
lapknot_test(test_knots SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_jam.cpp LIBS lapknot::engine lapknot::topology)
# Of the matrix the sanitizer build runs the hand-speed pulls of two knots from the sharp start
# (200 s there, 10 s in Release): long-physics, as the knot pulled into its jam and on is taken
# through the sanitizers by test_physics (Simulator.OverhandKnotPulledTightAtHalfAMetrePerSecond...,
# Extreme.JammedKnotHoldsThirtyNewtons, Extreme.KnotPulledPastItsJamHolds: the same contact, guard
# and solver code, 55 s there). Its violent start (22 s there) stays in the sanitizer run.
# (ctest names a parameterised test with its parameters.)
set(jam_case FiveKnotsThreeStartsThreeSpeeds/JamMatrix.KeepsItsKnotThroughTheJamToTwentyNewtons)
lapknot_test(test_knots_jam_matrix SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_jam_matrix.cpp LIBS lapknot::topology
             LABELS slow LONG_PHYSICS "${jam_case}/overhand_sharp_500mm_per_s  # GetParam() = (0, sharp, 0.5)"
                                      "${jam_case}/square_sharp_500mm_per_s  # GetParam() = (2, sharp, 0.5)")
