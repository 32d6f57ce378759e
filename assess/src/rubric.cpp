#include "lapknot/assess/rubric.hpp"

namespace lapknot::assess {

const char* to_string(CompareOp op) {
  switch (op) {
    case CompareOp::less_equal: return "<=";
    case CompareOp::less: return "<";
    case CompareOp::greater_equal: return ">=";
    case CompareOp::greater: return ">";
    case CompareOp::equal: return "==";
  }
  return "?";
}

bool parse_compare_op(std::string_view text, CompareOp& op) {
  for (CompareOp candidate : {CompareOp::less_equal, CompareOp::less, CompareOp::greater_equal, CompareOp::greater,
                              CompareOp::equal}) {
    if (text == to_string(candidate)) {
      op = candidate;
      return true;
    }
  }
  return false;
}

// NaN compares false everywhere, so an unmeasured value never passes a criterion.
bool compare(double value, CompareOp op, double threshold) {
  switch (op) {
    case CompareOp::less_equal: return value <= threshold;
    case CompareOp::less: return value < threshold;
    case CompareOp::greater_equal: return value >= threshold;
    case CompareOp::greater: return value > threshold;
    case CompareOp::equal: return value == threshold;
  }
  return false;
}

}  // namespace lapknot::assess
