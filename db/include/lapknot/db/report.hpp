#pragma once
// Cohort reports for program directors: the data (CohortReport, built from the database in one
// read) and its renderings as CSV, JSON and one self-contained HTML file with inline SVG plots.
// xAPI statements are in xapi.hpp.
//
// Every score in a report is the attempt's effective score (instructor override, else the latest
// rescore, else the recorded score) and every pass is the effective pass, so the numbers agree
// with `lapknot review show`. Exercises are ordered by the cohort's first attempt at them, which
// follows the curriculum's unlock order without the database needing to read the curriculum.
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapknot/db/database.hpp"

namespace lapknot::db {

struct CurvePoint {
  Id attempt_id = 0;
  double score = 0.0;  // effective score, 0-100
  bool passed = false;
  TimePoint ended_at{};
  double guidance_level = 0.0;  // the haptic guidance it ran at (0: unguided; issue 31)
  AttemptStatus status = AttemptStatus::kComplete;  // an invalid one's score means nothing (schema 7)
  std::string status_reason;
};

// The guidance level an attempt ran at, from its metrics JSON ("guidance.level": {"value": ...});
// 0 when it has none (an unguided attempt, or one stored before guidance existed).
double guidance_level(const nlohmann::json& metrics);

struct ExerciseSummary {
  std::string exercise_id;
  std::optional<ProgressStatus> status;  // absent: no progress row (never opened for this trainee)
  int attempts = 0;                      // attempts stored (the learning curve's length), invalid ones too
  int invalid = 0;                       // of which a simulator fault stopped: left out of passes and scores
  int passes = 0;
  std::optional<int> attempts_to_proficiency;
  std::optional<double> best_score;
  std::optional<double> latest_score;
  std::vector<CurvePoint> curve;  // in the order attempted
};

struct TraineeSummary {
  Trainee trainee;
  std::vector<ExerciseSummary> exercises;  // one per report exercise, same order as CohortReport
};

struct CohortReport {
  std::string cohort;
  std::string database_path;
  TimePoint generated_at{};
  std::vector<std::string> exercise_ids;
  std::vector<TraineeSummary> trainees;
};

// Throws InputError naming the database when the cohort has no trainees (likely a typo).
CohortReport build_cohort_report(Database& database, const std::string& cohort);

// "proficient", "open", "locked" or "not started".
std::string status_text(const ExerciseSummary& summary);

// One row per (trainee, exercise); the learning curve shows an invalid attempt as "invalid", not
// its score, and the last column counts them. Fields that a spreadsheet would run as a formula (leading =, +,
// -, @) are prefixed with an apostrophe; the JSON rendering keeps text verbatim.
void write_csv(const CohortReport& report, std::ostream& out);
nlohmann::json to_json(const CohortReport& report);
void write_html(const CohortReport& report, std::ostream& out);
// The HTML report's inline SVG plots, also drawn by `lapknot serve`'s pages: one exercise's
// learning curve (effective score per attempt, passes filled) and the cohort's best scores per
// exercise (dots over a quartile box with the median).
std::string learning_curve_svg(const ExerciseSummary& row);
std::string distribution_svg(const CohortReport& report);

// The text of a JSON export (the cohort report, xAPI statements). Text stored before the database
// refused invalid UTF-8 (issue 28.7) made the whole export fail; its invalid bytes become U+FFFD.
std::string export_json_text(const nlohmann::json& document, int indent = 2);

// &, <, >, " and ' as entities: safe in element text and in quoted attributes.
std::string html_escape(const std::string& text);

}  // namespace lapknot::db
