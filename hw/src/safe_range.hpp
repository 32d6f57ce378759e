#pragma once
// The one check of a gain against its documented safe range (guidance.cpp, cues.cpp).
#include <cmath>
#include <cstdio>
#include <string>

#include "lapknot/common/error.hpp"

namespace lapknot::hw::detail {

// Throws InputError(source, field, "is V; allowed: a number from LOW to HIGH UNIT") unless value is
// a finite number in [low, high].
inline void check_safe_range(double value, double low, double high, const char* unit, const std::string& source,
                             const std::string& field) {
  if (std::isfinite(value) && value >= low && value <= high) return;
  char text[160];
  std::snprintf(text, sizeof text, "is %g; allowed: a number from %g to %g%s%s", value, low, high, *unit ? " " : "", unit);
  throw InputError(source, field, text);
}

}  // namespace lapknot::hw::detail
