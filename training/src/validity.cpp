#include "lapknot/training/validity.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "lapknot/training/attempt.hpp"
#include "lapknot/training/tying.hpp"

namespace lapknot::training {

namespace {

double mean_of(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()); }

double variance_of(const std::vector<double>& v, double mean) {
  double sum = 0;
  for (double x : v) sum += (x - mean) * (x - mean);
  return sum / static_cast<double>(v.size() - 1);
}

}  // namespace

double cohens_d(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() < 2 || b.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const double ma = mean_of(a), mb = mean_of(b);
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  const double pooled = ((na - 1) * variance_of(a, ma) + (nb - 1) * variance_of(b, mb)) / (na + nb - 2);
  if (pooled == 0) return ma == mb ? 0.0 : std::copysign(std::numeric_limits<double>::infinity(), ma - mb);
  return (ma - mb) / std::sqrt(pooled);
}

double roc_auc(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.empty() || b.empty()) return std::numeric_limits<double>::quiet_NaN();
  double u = 0;
  for (double x : a) {
    for (double y : b) u += x > y ? 1.0 : x == y ? 0.5 : 0.0;
  }
  return u / (static_cast<double>(a.size()) * static_cast<double>(b.size()));
}

ValidityAttempt validity_attempt(const curriculum::Exercise& exercise, const std::string& profile, std::uint64_t seed) {
  const std::string plan = plan_for_knot(exercise.required_knot, exercise.id);
  SessionSpec spec;
  spec.max_duration = exercise.rubric.cutoff_s;
  TieResult tie = run_tie(exercise.scene_path.string(), parse_throw_plan(plan), skill_profile(profile), seed, spec);
  const Assessment a = assess_session(tie.session, exercise);
  ValidityAttempt out;
  out.profile = profile;
  out.seed = seed;
  out.score = a.score.score;
  out.passed = a.score.passed;
  for (const auto& m : a.metrics.metrics()) {
    if (std::isfinite(m.value)) out.metrics[m.name] = m.value;
  }
  return out;
}

ValiditySummary summarise_validity(const std::string& exercise, const std::vector<ValidityAttempt>& attempts) {
  ValiditySummary s;
  s.exercise = exercise;
  std::vector<double> expert_scores, novice_scores;
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_metric;
  for (const ValidityAttempt& a : attempts) {
    ++s.attempts[a.profile];
    s.passes[a.profile] += a.passed;
    const bool expert = a.profile == "expert", novice = a.profile == "novice";
    if (!expert && !novice) continue;
    (expert ? expert_scores : novice_scores).push_back(a.score);
    for (const auto& [name, value] : a.metrics) (expert ? by_metric[name].first : by_metric[name].second).push_back(value);
  }
  auto separation = [](const std::string& name, const std::vector<double>& e, const std::vector<double>& n) {
    MetricSeparation m;
    m.name = name;
    m.expert_n = static_cast<int>(e.size());
    m.novice_n = static_cast<int>(n.size());
    if (!e.empty()) m.expert_mean = mean_of(e);
    if (!n.empty()) m.novice_mean = mean_of(n);
    m.d = cohens_d(e, n);
    m.auc = roc_auc(e, n);
    return m;
  };
  s.total = separation("score", expert_scores, novice_scores);
  for (const auto& [name, samples] : by_metric) {
    if (samples.first.size() < 2 || samples.second.size() < 2) continue;
    s.metrics.push_back(separation(name, samples.first, samples.second));
  }
  return s;
}

std::string validity_markdown(const ValiditySummary& s) {
  std::string out;
  char line[256];
  out += "| profile | attempts | passed |\n|---|---|---|\n";
  for (const auto& [profile, n] : s.attempts) {
    const int p = s.passes.count(profile) ? s.passes.at(profile) : 0;
    std::snprintf(line, sizeof line, "| %s | %d | %d (%.0f%%) |\n", profile.c_str(), n, p, 100.0 * p / std::max(1, n));
    out += line;
  }
  out += "\nExpert against novice (d: Cohen's d; AUC: the chance an expert's value exceeds a novice's, so "
         "below 0.5 where lower is better):\n\n| metric | expert mean | novice mean | d | AUC | n (expert, novice) |\n"
         "|---|---|---|---|---|---|\n";
  auto row = [&](const MetricSeparation& m) {
    std::snprintf(line, sizeof line, "| %s | %.4g | %.4g | %.2f | %.2f | %d, %d |\n", m.name.c_str(), m.expert_mean, m.novice_mean,
                  m.d, m.auc, m.expert_n, m.novice_n);
    out += line;
  };
  row(s.total);
  for (const auto& m : s.metrics) row(m);
  return out;
}

}  // namespace lapknot::training
