// The statistics of the validity study (issue 22.6) against closed forms and hand-worked cases.
#include <gtest/gtest.h>

#include <cmath>

#include "lapknot/training/validity.hpp"

using namespace lapknot;

TEST(Validity, CohensDIsTheMeanGapOverThePooledSd) {
  // a: mean 2, variance 1 (n - 1); b: mean 0, variance 1: d = 2.
  EXPECT_DOUBLE_EQ(training::cohens_d({1, 2, 3}, {-1, 0, 1}), 2.0);
  EXPECT_DOUBLE_EQ(training::cohens_d({-1, 0, 1}, {1, 2, 3}), -2.0);
  // Unequal sizes and spreads: a = {0, 4} (var 8), b = {1, 2, 3} (var 1): pooled (8 + 2) / 3.
  EXPECT_NEAR(training::cohens_d({0, 4}, {1, 2, 3}), 0.0, 1e-15);
  EXPECT_NEAR(training::cohens_d({2, 6}, {1, 2, 3}), 2.0 / std::sqrt(10.0 / 3.0), 1e-15);
  EXPECT_EQ(training::cohens_d({1, 1}, {1, 1}), 0.0);
  EXPECT_TRUE(std::isinf(training::cohens_d({2, 2}, {1, 1})));
  EXPECT_TRUE(std::isnan(training::cohens_d({1}, {1, 2})));
}

TEST(Validity, AucIsTheChanceAnAExceedsAB) {
  EXPECT_DOUBLE_EQ(training::roc_auc({3, 4}, {1, 2}), 1.0);
  EXPECT_DOUBLE_EQ(training::roc_auc({1, 2}, {3, 4}), 0.0);
  EXPECT_DOUBLE_EQ(training::roc_auc({1, 2}, {1, 2}), 0.5);
  // {1, 3} against {2}: one pair above, one below.
  EXPECT_DOUBLE_EQ(training::roc_auc({1, 3}, {2}), 0.5);
  // {2, 3, 5} against {1, 3}: pairs above 1+1+1+0+1+... = (2>1) (3>1) (5>1) (3=3: 0.5) (5>3) = 4.5 of 6.
  EXPECT_DOUBLE_EQ(training::roc_auc({2, 3, 5}, {1, 3}), 4.5 / 6.0);
}

TEST(Validity, SummaryCountsPassesAndSeparatesExpertFromNovice) {
  std::vector<training::ValidityAttempt> attempts;
  for (int k = 0; k < 4; ++k) {
    attempts.push_back({"expert", static_cast<std::uint64_t>(k), 90.0 + k, true, {{"time", 5.0 + k}}});
    attempts.push_back({"novice", static_cast<std::uint64_t>(k), 10.0 * k, k >= 2, {{"time", 20.0 + k}}});
    attempts.push_back({"intermediate", static_cast<std::uint64_t>(k), 50, true, {}});
  }
  const auto s = training::summarise_validity("x", attempts);
  EXPECT_EQ(s.attempts.at("expert"), 4);
  EXPECT_EQ(s.passes.at("novice"), 2);
  EXPECT_EQ(s.passes.at("intermediate"), 4);
  EXPECT_DOUBLE_EQ(s.total.auc, 1.0);
  EXPECT_GT(s.total.d, 2.0);
  ASSERT_EQ(s.metrics.size(), 1u);
  EXPECT_EQ(s.metrics[0].name, "time");
  EXPECT_DOUBLE_EQ(s.metrics[0].auc, 0.0);  // the expert is faster: lower is better
  EXPECT_NE(training::validity_markdown(s).find("| score |"), std::string::npos);
}
