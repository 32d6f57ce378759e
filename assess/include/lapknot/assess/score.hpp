#pragma once
// Scoring a metric set against a rubric, with every step of the arithmetic kept for the trainee
// and the instructor: penalties with their points, criteria with value and threshold, and plain
// sentences saying why ("time 130 s > 112 s").
#include <string>
#include <string_view>
#include <vector>

#include "lapknot/assess/metric_set.hpp"
#include "lapknot/assess/rubric.hpp"

namespace lapknot::assess {

struct AppliedPenalty {
  std::string metric;
  double value = 0.0;     // NaN when the metric was not measured (then points = 0)
  std::string unit;
  double weight = 0.0;
  double points = 0.0;    // weight * value
  bool measured = true;
};

struct CriterionResult {
  Criterion criterion;
  double value = 0.0;     // NaN when the metric was not measured
  std::string unit;
  bool measured = true;
  bool passed = false;    // for a zero condition: true when the condition holds (score zeroed)
};

struct ScoreResult {
  int rubric_version = 0;
  double time = 0.0;             // s, the rubric's time metric
  double penalty_points = 0.0;   // sum of applied penalties
  double raw = 0.0;              // cutoff - time - penalty_points
  double score = 0.0;            // 0..100
  bool zeroed = false;
  bool knot_required = false;
  bool knot_type_correct = true;
  bool passed = false;
  bool complete = true;          // false if a metric the rubric uses was not measured
  std::vector<AppliedPenalty> penalties;
  std::vector<CriterionResult> criteria;
  std::vector<CriterionResult> zero_conditions;
  std::vector<std::string> reasons;  // one sentence per failure, penalty or zeroing
};

// tied_knot_type: the knot-topology layer's name for the tied knot (kUnknot when none).
ScoreResult score_attempt(const Rubric& rubric, const MetricSet& metrics, KnotType tied_knot_type);

// The whole result as JSON text (for `lapknot assess` and the database).
std::string to_json_text(const ScoreResult& result, int indent = 2);

// A number as people read it: up to 6 significant digits, no trailing zeros ("130", "1.25").
std::string format_number(double value);

}  // namespace lapknot::assess
