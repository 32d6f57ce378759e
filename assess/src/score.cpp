#include "lapknot/assess/score.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>

#include "lapknot/assess/trace.hpp"  // kNotMeasured

namespace lapknot::assess {
namespace {

const char* negated(CompareOp op) {
  switch (op) {
    case CompareOp::less_equal: return ">";
    case CompareOp::less: return ">=";
    case CompareOp::greater_equal: return "<";
    case CompareOp::greater: return "<=";
    case CompareOp::equal: return "!=";
  }
  return "?";
}

// "130 s", "0" (flags and counts read better without a unit).
std::string with_unit(double value, const std::string& unit) {
  const bool silent = unit.empty() || unit == "flag" || unit == "count" || unit == "ratio";
  return format_number(value) + (silent ? "" : " " + unit);
}

CriterionResult evaluate(const Criterion& criterion, const MetricSet& metrics) {
  CriterionResult result;
  result.criterion = criterion;
  const Metric* metric = metrics.find(criterion.metric);
  result.measured = metric != nullptr && !std::isnan(metric->value);
  result.value = metric ? metric->value : kNotMeasured;
  result.unit = metric ? metric->unit : "";
  result.passed = result.measured && compare(result.value, criterion.op, criterion.threshold);
  return result;
}

nlohmann::json number_or_null(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

nlohmann::json criterion_json(const CriterionResult& c) {
  return {{"metric", c.criterion.metric}, {"op", to_string(c.criterion.op)},
          {"threshold", number_or_null(c.criterion.threshold)},
          {"value", number_or_null(c.value)},   {"unit", c.unit},
          {"measured", c.measured},             {"passed", c.passed}};
}

}  // namespace

std::string format_number(double value) {
  if (std::isnan(value)) return "not measured";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

namespace {

// The attempt's time, or nullptr when it was not measured (then there is no score).
const Metric* measured_time(const Rubric& rubric, const MetricSet& metrics, ScoreResult& result) {
  const Metric* time = metrics.find(rubric.time_metric);
  const bool time_measured = time != nullptr && std::isfinite(time->value);
  result.time = time_measured ? time->value : kNotMeasured;
  if (!time_measured) {
    result.complete = false;
    result.reasons.push_back(rubric.time_metric + " not measured: no score");
  }
  return time_measured ? time : nullptr;
}

void deduct_penalties(const std::vector<Penalty>& penalties, const MetricSet& metrics, ScoreResult& result) {
  for (const Penalty& penalty : penalties) {
    AppliedPenalty applied;
    applied.metric = penalty.metric;
    applied.weight = penalty.weight;
    const Metric* metric = metrics.find(penalty.metric);
    applied.measured = metric != nullptr && std::isfinite(metric->value);
    applied.value = metric ? metric->value : kNotMeasured;
    applied.unit = metric ? metric->unit : "";
    if (applied.measured) {
      applied.points = penalty.weight * applied.value;
      result.penalty_points += applied.points;
      if (applied.points != 0.0)
        result.reasons.push_back("penalty " + penalty.metric + " " + with_unit(applied.value, applied.unit) + " x " +
                                 format_number(penalty.weight) + " = " + format_number(applied.points) + " points");
    } else {
      result.complete = false;
      result.reasons.push_back("penalty " + penalty.metric + " not measured: no points deducted");
    }
    result.penalties.push_back(applied);
  }
}

void check_criteria(const std::vector<Criterion>& criteria, const MetricSet& metrics, ScoreResult& result) {
  for (const Criterion& criterion : criteria) {
    CriterionResult c = evaluate(criterion, metrics);
    if (!c.measured) {
      result.complete = false;
      result.reasons.push_back(criterion.metric + " not measured (needs " + to_string(criterion.op) + " " +
                               format_number(criterion.threshold) + ")");
    } else if (!c.passed) {
      result.reasons.push_back(criterion.metric + " " + with_unit(c.value, c.unit) + " " + negated(criterion.op) + " " +
                               with_unit(criterion.threshold, c.unit));
    }
    result.criteria.push_back(c);
  }
}

void check_zero_conditions(const std::vector<Criterion>& zero_if, const MetricSet& metrics, ScoreResult& result) {
  for (const Criterion& condition : zero_if) {
    CriterionResult c = evaluate(condition, metrics);
    if (c.passed) {
      result.zeroed = true;
      result.reasons.push_back("score zero: " + condition.metric + " " + with_unit(c.value, c.unit) + " " +
                               to_string(condition.op) + " " + with_unit(condition.threshold, c.unit));
    }
    result.zero_conditions.push_back(c);
  }
}

void check_knot_type(const Rubric& rubric, KnotType tied_knot_type, ScoreResult& result) {
  result.knot_required = rubric.required_knot.has_value();
  if (result.knot_required && tied_knot_type != *rubric.required_knot) {
    result.knot_type_correct = false;
    result.zeroed = true;
    const std::string required(to_string(*rubric.required_knot));
    result.reasons.push_back(tied_knot_type == KnotType::kUnknot
                                 ? "score zero: no knot tied, " + required + " required"
                                 : "score zero: " + std::string(to_string(tied_knot_type)) + " tied, " + required + " required");
  }
}

// The score from the time and the points: the cutoff less both, out of the normaliser, 0 to 100;
// 0 without a time or when zeroed. Passed: timed, not zeroed, every criterion met.
void final_score(const Rubric& rubric, const Metric* time, ScoreResult& result) {
  const bool time_measured = time != nullptr;
  const double normaliser = rubric.normaliser_s > 0.0 ? rubric.normaliser_s : rubric.cutoff_s;
  result.raw = time_measured ? rubric.cutoff_s - result.time - result.penalty_points : kNotMeasured;
  if (time_measured && result.time > rubric.cutoff_s)
    result.reasons.push_back(rubric.time_metric + " " + with_unit(result.time, time->unit) + " > cutoff " +
                             format_number(rubric.cutoff_s) + " s");
  if (!time_measured || result.zeroed || !(normaliser > 0.0)) {
    result.score = 0.0;
  } else {
    result.score = std::clamp(result.raw / normaliser * 100.0, 0.0, 100.0);
  }

  result.passed = time_measured && !result.zeroed &&
                  std::all_of(result.criteria.begin(), result.criteria.end(),
                              [](const CriterionResult& c) { return c.passed; });
}

}  // namespace

ScoreResult score_attempt(const Rubric& rubric, const MetricSet& metrics, KnotType tied_knot_type) {
  ScoreResult result;
  result.rubric_version = rubric.version;
  const Metric* time = measured_time(rubric, metrics, result);
  deduct_penalties(rubric.penalties, metrics, result);
  check_criteria(rubric.criteria, metrics, result);
  check_zero_conditions(rubric.zero_if, metrics, result);
  check_knot_type(rubric, tied_knot_type, result);
  final_score(rubric, time, result);
  return result;
}

std::string to_json_text(const ScoreResult& result, int indent) {
  nlohmann::json doc;
  doc["rubric_version"] = result.rubric_version;
  doc["time"] = number_or_null(result.time);
  doc["penalty_points"] = result.penalty_points;
  doc["raw"] = number_or_null(result.raw);
  doc["score"] = result.score;
  doc["passed"] = result.passed;
  doc["zeroed"] = result.zeroed;
  doc["complete"] = result.complete;
  doc["knot_required"] = result.knot_required;
  doc["knot_type_correct"] = result.knot_type_correct;
  nlohmann::json penalties = nlohmann::json::array();
  for (const AppliedPenalty& p : result.penalties)
    penalties.push_back({{"metric", p.metric}, {"value", number_or_null(p.value)}, {"unit", p.unit},
                         {"weight", p.weight}, {"points", p.points}, {"measured", p.measured}});
  doc["penalties"] = penalties;
  nlohmann::json criteria = nlohmann::json::array();
  for (const CriterionResult& c : result.criteria) criteria.push_back(criterion_json(c));
  doc["criteria"] = criteria;
  nlohmann::json zero = nlohmann::json::array();
  for (const CriterionResult& c : result.zero_conditions) zero.push_back(criterion_json(c));
  doc["zero_conditions"] = zero;
  doc["reasons"] = result.reasons;
  return doc.dump(indent);
}

}  // namespace lapknot::assess
