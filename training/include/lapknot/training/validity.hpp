#pragma once
// Validity measured (issue 22.6): do the scores tell an expert from a novice? A synthetic cohort
// of virtual trainees (training/tying.hpp), each profile over seeds, is assessed under one
// exercise; per metric and for the total score, expert against novice: the means, Cohen's d and
// the area under the ROC curve, and each profile's pass rate. docs/validity.md has a run.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lapknot/curriculum/curriculum.hpp"

namespace lapknot::training {

// Cohen's d of a against b: (mean a - mean b) / pooled sd, the pooled variance weighting each
// sample's (n - 1). 0 when both samples are constant and equal; +-infinity when constant and
// different. Needs at least two values in each.
double cohens_d(const std::vector<double>& a, const std::vector<double>& b);
// Area under the ROC curve of a against b: the chance that a value drawn from a exceeds one drawn
// from b, ties counted half (the Mann-Whitney U over n_a n_b). 1: every a above every b.
double roc_auc(const std::vector<double>& a, const std::vector<double>& b);

// One assessed attempt of a virtual trainee.
struct ValidityAttempt {
  std::string profile;
  std::uint64_t seed = 0;
  double score = 0;
  bool passed = false;
  std::map<std::string, double> metrics;  // the finite ones, by name
};

// Ties `exercise` once with `profile` and `seed` and assesses it (the plan is the exercise's
// required knot). Throws InputError when the exercise asks for a knot the policy has no plan for.
ValidityAttempt validity_attempt(const curriculum::Exercise& exercise, const std::string& profile, std::uint64_t seed);

struct MetricSeparation {
  std::string name;
  double expert_mean = 0, novice_mean = 0;
  double d = 0, auc = 0.5;   // expert against novice
  int expert_n = 0, novice_n = 0;
};

struct ValiditySummary {
  std::string exercise;
  std::map<std::string, int> attempts, passes;  // by profile
  MetricSeparation total;                      // the score
  std::vector<MetricSeparation> metrics;       // every metric both profiles have at least twice
};
ValiditySummary summarise_validity(const std::string& exercise, const std::vector<ValidityAttempt>& attempts);
std::string validity_markdown(const ValiditySummary& summary);

}  // namespace lapknot::training
