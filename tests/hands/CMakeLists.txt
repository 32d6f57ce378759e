# Varied hands (issue 19.7): every expert run of data/experts.json played by a few seeded people
# (hw/variation.hpp), asserting rates, not one path (style.md 12). One ctest test per exercise, so
# ctest -j runs them side by side; whole sessions (the FLS tie about 50 s each in Release), so slow.
if(LAPKNOT_SANITIZE)
  return()  # whole sessions: ASan would make them ~20 times slower; the unit tests cover the code
endif()
lapknot_test(test_varied_hands SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_varied_hands.cpp LIBS lapknot::training
             LABELS slow)
