#include "lapknot/assess/accuracy.hpp"

#include <cmath>
#include <limits>

namespace lapknot::assess {

std::vector<double> puncture_errors(std::span<const Vec3> punctures, std::span<const Vec3> marks) {
  std::vector<double> errors;
  if (marks.empty()) return errors;
  errors.reserve(punctures.size());
  for (const Vec3& p : punctures) {
    double best = std::numeric_limits<double>::infinity();
    for (const Vec3& m : marks) best = std::min(best, std::hypot(p[0] - m[0], p[1] - m[1], p[2] - m[2]));
    errors.push_back(best);
  }
  return errors;
}

}  // namespace lapknot::assess
