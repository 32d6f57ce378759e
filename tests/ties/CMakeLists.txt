# The virtual trainee's rates over seeds (issue 21): whole ties, 20-30 seeds a cohort (about a minute
# of CPU each in Release), so slow. One ctest test per cohort: each process runs its own cohort
# once and every assertion about it reads that one run.
if(LAPKNOT_SANITIZE)
  return()  # whole sessions: ASan would make them ~20 times slower; tests/training covers the code
endif()
# COST: 60-190 s each, the longest tests of the Release run, so they start first.
lapknot_test(test_virtual_trainee SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_virtual_trainee.cpp LIBS lapknot::training
             LABELS slow COST 120)
# The knot-security pull on the scripted ties' knots (issue 22.4): four whole sessions, once.
lapknot_test(test_knot_security SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_knot_security.cpp LIBS lapknot::training
             LABELS slow COST 40)
