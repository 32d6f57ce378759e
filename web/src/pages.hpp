#pragma once
// The server's HTML pages, built from what the handlers read (server.cpp decides who may see what;
// these only render). Every piece of stored or user text goes through html_escape; pages have no
// scripts (the Content-Security-Policy forbids them) and no external resources.
#include <optional>
#include <string>
#include <vector>

#include "lapknot/db/database.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/web/server.hpp"

namespace lapknot::web::pages {

// Who is looking, for the header (and the CSRF token of the logout and review forms).
struct Viewer {
  std::string name;
  db::Role role = db::Role::kTrainee;
  std::string csrf;
};

struct AttemptRow {
  db::Attempt attempt;
  std::string trainee_name;
  std::string cohort;
  bool reviewed = false;
};

// One metric of one exercise over the attempts of each trainee, with the rubric's target.
struct MetricChart {
  std::string exercise_id;
  std::string metric;
  std::string unit;
  std::string op;                 // the criterion's comparison, e.g. "<="
  std::optional<double> target;   // the criterion's threshold (the latest rubric's)
  std::vector<std::pair<std::string, std::vector<double>>> series;  // trainee name, values in order
};

struct CohortRow {
  std::string cohort;
  int trainees = 0;
  int attempts = 0;
};

std::string login(const std::string& csrf, const std::string& next, const std::string& message);
std::string error(const Viewer* viewer, int status, const std::string& message);
std::string trainee(const Viewer& viewer, const db::TraineeSummary& summary, const std::vector<db::Attempt>& attempts);
std::string attempt(const Viewer& viewer, const db::Trainee& trainee, const db::Attempt& attempt,
                    const std::vector<db::Review>& reviews, const std::vector<db::AuditEntry>& audit, bool can_review,
                    bool rescores, bool pictures, const std::vector<ToolPath>& tool_paths, const std::string& message);
std::string review_queue(const Viewer& viewer, const std::vector<AttemptRow>& rows);
std::string cohorts(const Viewer& viewer, const std::vector<CohortRow>& rows);
std::string cohort(const Viewer& viewer, const db::CohortReport& report, const std::vector<MetricChart>& charts);
std::string audit(const Viewer& viewer, const std::vector<db::AuditEntry>& entries);

}  // namespace lapknot::web::pages
