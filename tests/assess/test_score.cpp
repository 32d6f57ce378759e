#include "lapknot/assess/score.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

namespace lapknot::assess {
namespace {

// The FLS intracorporeal rubric of the bundled curriculum, in code.
Rubric fls_rubric() {
  Rubric r;
  r.version = 3;
  r.cutoff_s = 600.0;
  r.penalties = {{"puncture.error_total", 1.0}, {"slit_gap", 1.0}, {"knot.insecure", 20.0}};
  r.criteria = {{"time", CompareOp::less_equal, 112.0},
                {"puncture.error_max", CompareOp::less_equal, 1.0},
                {"knot.secure", CompareOp::equal, 1.0}};
  r.zero_if = {{"tissue.avulsion", CompareOp::equal, 1.0}};
  r.required_knot = KnotType::kFlsIntracorporeal;
  return r;
}

MetricSet good_attempt(double time) {
  MetricSet m;
  m.set("time", time, "s");
  m.set("puncture.error_total", 1.5, "mm");
  m.set("puncture.error_max", 1.0, "mm");
  m.set("slit_gap", 0.5, "mm");
  m.set("knot.insecure", 0.0, "flag");
  m.set("knot.secure", 1.0, "flag");
  m.set("tissue.avulsion", 0.0, "flag");
  return m;
}

constexpr KnotType kKnot = KnotType::kFlsIntracorporeal;

TEST(Score, ArithmeticFollowsTheRubric) {
  const ScoreResult r = score_attempt(fls_rubric(), good_attempt(100.0), kKnot);
  EXPECT_DOUBLE_EQ(r.penalty_points, 2.0);
  EXPECT_DOUBLE_EQ(r.raw, 600.0 - 100.0 - 2.0);
  EXPECT_DOUBLE_EQ(r.score, 498.0 / 600.0 * 100.0);
  EXPECT_TRUE(r.passed);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.rubric_version, 3);
  ASSERT_EQ(r.penalties.size(), 3u);
  EXPECT_EQ(r.penalties[0].metric, "puncture.error_total");
  EXPECT_DOUBLE_EQ(r.penalties[0].points, 1.5);
  EXPECT_DOUBLE_EQ(r.penalties[1].points, 0.5);
  EXPECT_DOUBLE_EQ(r.penalties[2].points, 0.0);
  ASSERT_EQ(r.criteria.size(), 3u);
  for (const CriterionResult& c : r.criteria) EXPECT_TRUE(c.passed) << c.criterion.metric;
  // Penalties with points are explained, nothing else is.
  ASSERT_EQ(r.reasons.size(), 2u);
  EXPECT_EQ(r.reasons[0], "penalty puncture.error_total 1.5 mm x 1 = 1.5 points");
}

TEST(Score, TimeCriterionAtAndAroundItsThreshold) {
  EXPECT_TRUE(score_attempt(fls_rubric(), good_attempt(112.0), kKnot).passed);  // exactly at: <= passes
  EXPECT_TRUE(score_attempt(fls_rubric(), good_attempt(111.99), kKnot).passed);
  const ScoreResult above = score_attempt(fls_rubric(), good_attempt(112.01), kKnot);
  EXPECT_FALSE(above.passed);
  EXPECT_FALSE(above.criteria[0].passed);
  EXPECT_DOUBLE_EQ(above.criteria[0].value, 112.01);
  EXPECT_DOUBLE_EQ(above.criteria[0].criterion.threshold, 112.0);
  EXPECT_GT(above.score, 0.0);  // failing a criterion does not zero the score
  EXPECT_EQ(above.reasons.back(), "time 112.01 s > 112 s");
  EXPECT_EQ(score_attempt(fls_rubric(), good_attempt(130.0), kKnot).reasons.back(), "time 130 s > 112 s");
}

TEST(Score, ErrorCriterionAtAndAroundItsThreshold) {
  for (double error : {0.999, 1.0, 1.001}) {
    MetricSet m = good_attempt(100.0);
    m.set("puncture.error_max", error, "mm");
    EXPECT_EQ(score_attempt(fls_rubric(), m, kKnot).passed, error <= 1.0) << error;
  }
  MetricSet m = good_attempt(100.0);
  m.set("puncture.error_max", 1.001, "mm");
  EXPECT_EQ(score_attempt(fls_rubric(), m, kKnot).reasons.back(), "puncture.error_max 1.001 mm > 1 mm");
}

TEST(Score, StrictAndLowerBoundOperatorsAtTheirEdges) {
  Rubric r;
  r.criteria = {{"left.movements", CompareOp::less, 50.0}, {"left.sparc", CompareOp::greater, -3.0},
                {"economy.time", CompareOp::greater_equal, 0.5}};
  auto passes = [&](double movements, double sparc_value, double economy) {
    MetricSet m;
    m.set("time", 10.0, "s");
    m.set("left.movements", movements, "count");
    m.set("left.sparc", sparc_value, "");
    m.set("economy.time", economy, "ratio");
    return score_attempt(r, m, KnotType::kUnknot).passed;
  };
  EXPECT_TRUE(passes(49.0, -2.9, 0.5));
  EXPECT_FALSE(passes(50.0, -2.9, 0.5));    // at a strict bound fails
  EXPECT_FALSE(passes(49.0, -3.0, 0.5));
  EXPECT_TRUE(passes(49.0, -2.999, 0.5));
  EXPECT_FALSE(passes(49.0, -2.9, 0.4999));  // just below >=
  MetricSet m;
  m.set("time", 10.0, "s");
  m.set("left.movements", 50.0, "count");
  m.set("left.sparc", -3.5, "");
  m.set("economy.time", 0.2, "ratio");
  const ScoreResult result = score_attempt(r, m, KnotType::kUnknot);
  ASSERT_EQ(result.reasons.size(), 3u);
  EXPECT_EQ(result.reasons[0], "left.movements 50 >= 50");
  EXPECT_EQ(result.reasons[1], "left.sparc -3.5 <= -3");
  EXPECT_EQ(result.reasons[2], "economy.time 0.2 < 0.5");
}

TEST(Score, SlipFailsTheEqualityCriterion) {
  MetricSet m = good_attempt(100.0);
  m.set("knot.secure", 0.0, "flag");
  m.set("knot.insecure", 1.0, "flag");
  const ScoreResult r = score_attempt(fls_rubric(), m, kKnot);
  EXPECT_FALSE(r.passed);
  EXPECT_DOUBLE_EQ(r.penalty_points, 22.0);
  EXPECT_EQ(r.reasons.back(), "knot.secure 0 != 1");
}

TEST(Score, AvulsionZeroesTheScore) {
  MetricSet m = good_attempt(100.0);
  m.set("tissue.avulsion", 1.0, "flag");
  const ScoreResult r = score_attempt(fls_rubric(), m, kKnot);
  EXPECT_TRUE(r.zeroed);
  EXPECT_EQ(r.score, 0.0);
  EXPECT_FALSE(r.passed);
  EXPECT_TRUE(r.zero_conditions[0].passed);
  EXPECT_EQ(r.reasons.back(), "score zero: tissue.avulsion 1 == 1");
}

TEST(Score, WrongOrMissingKnotZeroesTheScore) {
  const ScoreResult granny = score_attempt(fls_rubric(), good_attempt(100.0), KnotType::kGranny);
  EXPECT_TRUE(granny.zeroed);
  EXPECT_FALSE(granny.knot_type_correct);
  EXPECT_EQ(granny.score, 0.0);
  EXPECT_EQ(granny.reasons.back(), "score zero: granny tied, fls-intracorporeal required");
  EXPECT_EQ(score_attempt(fls_rubric(), good_attempt(100.0), KnotType::kUnknot).reasons.back(),
            "score zero: no knot tied, fls-intracorporeal required");
  Rubric no_knot = fls_rubric();
  no_knot.required_knot.reset();
  EXPECT_TRUE(score_attempt(no_knot, good_attempt(100.0), KnotType::kGranny).passed);
}

TEST(Score, NormalisesAndClamps) {
  Rubric r = fls_rubric();
  r.normaliser_s = 500.0;
  EXPECT_DOUBLE_EQ(score_attempt(r, good_attempt(100.0), kKnot).score, 498.0 / 500.0 * 100.0);
  r.normaliser_s = 400.0;  // raw 498 > normaliser: clamped
  EXPECT_DOUBLE_EQ(score_attempt(r, good_attempt(100.0), kKnot).score, 100.0);
  const ScoreResult late = score_attempt(fls_rubric(), good_attempt(650.0), kKnot);
  EXPECT_EQ(late.score, 0.0);
  EXPECT_LT(late.raw, 0.0);
  EXPECT_EQ(late.reasons.back(), "time 650 s > cutoff 600 s");
}

TEST(Score, MissingMetricsFailAndAreNamed) {
  MetricSet m = good_attempt(100.0);
  MetricSet partial;
  for (const Metric& metric : m.metrics())
    if (metric.name != "puncture.error_max" && metric.name != "slit_gap") partial.set(metric.name, metric.value, metric.unit);
  const ScoreResult r = score_attempt(fls_rubric(), partial, kKnot);
  EXPECT_FALSE(r.complete);
  EXPECT_FALSE(r.passed);
  EXPECT_FALSE(r.criteria[1].measured);
  EXPECT_TRUE(std::isnan(r.penalties[1].value));
  EXPECT_EQ(r.penalties[1].points, 0.0);
  EXPECT_NE(std::find(r.reasons.begin(), r.reasons.end(), "penalty slit_gap not measured: no points deducted"),
            r.reasons.end());
  EXPECT_NE(std::find(r.reasons.begin(), r.reasons.end(), "puncture.error_max not measured (needs <= 1)"),
            r.reasons.end());

  MetricSet no_time;
  const ScoreResult none = score_attempt(fls_rubric(), no_time, kKnot);
  EXPECT_EQ(none.score, 0.0);
  EXPECT_FALSE(none.passed);
  EXPECT_EQ(none.reasons.front(), "time not measured: no score");
}

TEST(Score, JsonListsEveryPart) {
  const ScoreResult r = score_attempt(fls_rubric(), good_attempt(130.0), kKnot);
  const nlohmann::json doc = nlohmann::json::parse(to_json_text(r));
  EXPECT_DOUBLE_EQ(doc["score"].get<double>(), r.score);
  EXPECT_FALSE(doc["passed"].get<bool>());
  EXPECT_EQ(doc["penalties"].size(), 3u);
  EXPECT_EQ(doc["criteria"].size(), 3u);
  EXPECT_EQ(doc["criteria"][0]["op"], "<=");
  EXPECT_EQ(doc["criteria"][0]["threshold"], 112.0);
  EXPECT_FALSE(doc["criteria"][0]["passed"].get<bool>());
  EXPECT_EQ(doc["reasons"].back(), "time 130 s > 112 s");
}

TEST(FormatNumber, IsShortAndExact) {
  EXPECT_EQ(format_number(130.0), "130");
  EXPECT_EQ(format_number(1.25), "1.25");
  EXPECT_EQ(format_number(-0.5), "-0.5");
  EXPECT_EQ(format_number(std::nan("")), "not measured");
}

}  // namespace
}  // namespace lapknot::assess
