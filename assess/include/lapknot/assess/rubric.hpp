#pragma once
// A rubric: how one exercise turns a metric set into a 0-100 score and a pass, as plain data.
//
// FLS/MISTELS style: raw = cutoff - time - sum(weight_i * value_i); score = raw / normaliser * 100
// clamped to [0, 100]; zero when a zero condition holds (e.g. tissue avulsion) or the wrong knot
// was tied. Pass needs every criterion met, no zero condition and the right knot. The curriculum
// reads rubrics from JSON (curriculum/rubric_json); this header has no JSON.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lapknot/common/knot_type.hpp"

namespace lapknot::assess {

enum class CompareOp { less_equal, less, greater_equal, greater, equal };

// "<=", "<", ">=", ">", "=="
const char* to_string(CompareOp op);
// False if `text` is not one of the five spellings.
bool parse_compare_op(std::string_view text, CompareOp& op);
bool compare(double value, CompareOp op, double threshold);

struct Criterion {
  std::string metric;
  CompareOp op = CompareOp::less_equal;
  double threshold = 0.0;
};

struct Penalty {
  std::string metric;
  double weight = 1.0;  // points (seconds of the time scale) per unit of the metric
};

struct Rubric {
  int version = 1;                   // bumped by the author when scoring changes
  std::string time_metric = "time";
  double cutoff_s = 600.0;
  double normaliser_s = 0.0;         // 0: use cutoff_s
  std::vector<Penalty> penalties;
  std::vector<Criterion> criteria;   // all must hold to pass
  std::vector<Criterion> zero_if;    // any holding sets the score to 0 and fails
  std::optional<KnotType> required_knot;  // none: no knot required
};

}  // namespace lapknot::assess
