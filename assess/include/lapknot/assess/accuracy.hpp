#pragma once
// Accuracy of needle placement: how far each puncture lies from the target marks.
#include <span>
#include <vector>

#include "lapknot/assess/trace.hpp"

namespace lapknot::assess {

// For each puncture, the distance (m) to the nearest target mark. With as many punctures as marks
// the FLS reading is "entry near the entry mark, exit near the exit mark"; nearest-mark matching
// gives that whenever the punctures are closer to their own mark than to the other one (marks are
// centimetres apart, errors millimetres), and still gives an answer for extra or missing punctures.
// Empty if there are no marks.
std::vector<double> puncture_errors(std::span<const Vec3> punctures, std::span<const Vec3> marks);

}  // namespace lapknot::assess
