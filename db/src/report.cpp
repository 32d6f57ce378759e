// Cohort report data and its CSV/JSON renderings (see report.hpp).
#include "lapknot/db/report.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <ostream>
#include <string_view>

#include "lapknot/common/error.hpp"

namespace lapknot::db {

namespace {

std::string csv_field(const std::string& text) {
  std::string value = text;
  // Spreadsheets execute cells starting with these as formulas (CSV injection), also after a
  // leading TAB or CR, which they skip.
  if (!value.empty() && std::string_view("=+-@\t\r").find(value[0]) != std::string_view::npos) {
    value.insert(value.begin(), '\'');
  }
  if (value.find_first_of(",\"\r\n") == std::string::npos) return value;
  std::string quoted = "\"";
  for (char c : value) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

std::string number_text(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f", value);
  return text;
}

std::string optional_number(const std::optional<double>& value) { return value ? number_text(*value) : ""; }

nlohmann::json optional_json(const std::optional<double>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

}  // namespace

std::string status_text(const ExerciseSummary& summary) {
  return summary.status ? to_string(*summary.status) : "not started";
}

namespace {

// The reads of build_cohort_report, made inside its snapshot.
CohortReport collect_cohort_report(Database& database, const std::string& cohort) {
  CohortReport report;
  report.cohort = cohort;
  report.database_path = database.path();
  report.generated_at = std::chrono::system_clock::now();
  const auto trainees = database.list_trainees(cohort);
  if (trainees.empty()) {
    throw InputError(database.path(), "--cohort",
                     "no trainees in cohort '" + cohort + "'; see `lapknot trainee list`");
  }
  const auto attempts = database.list_attempts(AttemptFilter{std::nullopt, cohort, std::nullopt});

  // Exercise order: the cohort's first attempt at each, then exercises known only from progress rows.
  std::map<std::string, TimePoint> first_attempt;
  for (const auto& attempt : attempts) {
    auto [it, inserted] = first_attempt.emplace(attempt.record.exercise_id, attempt.record.ended_at);
    if (!inserted) it->second = std::min(it->second, attempt.record.ended_at);
  }
  std::vector<std::pair<TimePoint, std::string>> ordered;
  for (const auto& [exercise, when] : first_attempt) ordered.emplace_back(when, exercise);
  std::sort(ordered.begin(), ordered.end());
  for (const auto& entry : ordered) report.exercise_ids.push_back(entry.second);
  std::vector<std::string> progress_only;
  std::map<Id, std::vector<ProgressRecord>> progress_by_trainee;
  for (const auto& trainee : trainees) {
    progress_by_trainee[trainee.id] = database.list_progress(trainee.id);
    for (const auto& record : progress_by_trainee[trainee.id]) {
      if (!first_attempt.count(record.exercise_id) &&
          std::find(progress_only.begin(), progress_only.end(), record.exercise_id) == progress_only.end()) {
        progress_only.push_back(record.exercise_id);
      }
    }
  }
  std::sort(progress_only.begin(), progress_only.end());
  report.exercise_ids.insert(report.exercise_ids.end(), progress_only.begin(), progress_only.end());

  for (const auto& trainee : trainees) {
    TraineeSummary summary{trainee, {}};
    for (const auto& exercise : report.exercise_ids) {
      ExerciseSummary row;
      row.exercise_id = exercise;
      for (const auto& record : progress_by_trainee[trainee.id]) {
        if (record.exercise_id == exercise) {
          row.status = record.status;
          row.attempts_to_proficiency = record.attempts_to_proficiency;
        }
      }
      // list_attempts orders by trainee, exercise, end time: the curve comes out in attempt order.
      for (const auto& attempt : attempts) {
        if (attempt.record.trainee_id != trainee.id || attempt.record.exercise_id != exercise) continue;
        const CurvePoint point{attempt.id,
                               attempt.effective_score(),
                               attempt.effective_passed(),
                               attempt.record.ended_at,
                               guidance_level(attempt.record.metrics),
                               attempt.record.status,
                               attempt.record.status_reason};
        row.curve.push_back(point);
        row.attempts += 1;
        if (point.status == AttemptStatus::kInvalid) {
          // Stopped by the simulator: neither a pass nor a score of the trainee's.
          row.invalid += 1;
          continue;
        }
        row.passes += point.passed ? 1 : 0;
        row.best_score = std::max(row.best_score.value_or(point.score), point.score);
        row.latest_score = point.score;
      }
      summary.exercises.push_back(std::move(row));
    }
    report.trainees.push_back(std::move(summary));
  }
  return report;
}

}  // namespace

double guidance_level(const nlohmann::json& metrics) {
  if (!metrics.is_object()) return 0;
  const auto it = metrics.find("guidance.level");
  if (it == metrics.end() || !it->is_object()) return 0;
  const auto value = it->find("value");
  return value != it->end() && value->is_number() ? value->get<double>() : 0.0;
}

CohortReport build_cohort_report(Database& database, const std::string& cohort) {
  // One snapshot: writers committing meanwhile cannot make an attempt and its progress disagree.
  CohortReport result;
  database.read_snapshot([&] { result = collect_cohort_report(database, cohort); });
  return result;
}

void write_csv(const CohortReport& report, std::ostream& out) {
  out << "trainee_id,external_id,name,cohort,exercise_id,status,attempts,passes,attempts_to_proficiency,"
         "best_score,latest_score,learning_curve,invalid_attempts\n";
  for (const auto& trainee : report.trainees) {
    for (const auto& row : trainee.exercises) {
      std::string curve;
      for (const auto& point : row.curve) {
        if (!curve.empty()) curve += ';';
        curve += point.status == AttemptStatus::kInvalid ? "invalid" : number_text(point.score);
      }
      out << trainee.trainee.id << ',' << csv_field(trainee.trainee.external_id.value_or("")) << ','
          << csv_field(trainee.trainee.display_name) << ',' << csv_field(trainee.trainee.cohort) << ','
          << csv_field(row.exercise_id) << ',' << status_text(row) << ',' << row.attempts << ',' << row.passes << ','
          << (row.attempts_to_proficiency ? std::to_string(*row.attempts_to_proficiency) : "") << ','
          << optional_number(row.best_score) << ',' << optional_number(row.latest_score) << ',' << csv_field(curve)
          << ',' << row.invalid << '\n';
    }
  }
}

std::string export_json_text(const nlohmann::json& document, int indent) {
  return document.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

nlohmann::json to_json(const CohortReport& report) {
  nlohmann::json trainees = nlohmann::json::array();
  for (const auto& trainee : report.trainees) {
    nlohmann::json exercises = nlohmann::json::array();
    for (const auto& row : trainee.exercises) {
      nlohmann::json curve = nlohmann::json::array();
      for (const auto& point : row.curve) {
        nlohmann::json entry = {{"attempt_id", point.attempt_id},
                                {"score", point.score},
                                {"passed", point.passed},
                                {"ended_at", format_timestamp(point.ended_at)}};
        if (point.guidance_level > 0) entry["guidance_level"] = point.guidance_level;  // guided: the stage's level
        entry["status"] = to_string(point.status);
        if (!point.status_reason.empty()) entry["status_reason"] = point.status_reason;
        curve.push_back(std::move(entry));
      }
      exercises.push_back({{"exercise_id", row.exercise_id},
                           {"status", status_text(row)},
                           {"attempts", row.attempts},
                           {"passes", row.passes},
                           {"invalid_attempts", row.invalid},
                           {"attempts_to_proficiency", row.attempts_to_proficiency
                                                           ? nlohmann::json(*row.attempts_to_proficiency)
                                                           : nlohmann::json(nullptr)},
                           {"best_score", optional_json(row.best_score)},
                           {"latest_score", optional_json(row.latest_score)},
                           {"learning_curve", curve}});
    }
    trainees.push_back({{"id", trainee.trainee.id},
                        {"external_id", trainee.trainee.external_id ? nlohmann::json(*trainee.trainee.external_id)
                                                                    : nlohmann::json(nullptr)},
                        {"name", trainee.trainee.display_name},
                        {"exercises", exercises}});
  }
  return {{"format", "lapknot-cohort-report"},
          {"format_version", 1},
          {"cohort", report.cohort},
          {"generated_at", format_timestamp(report.generated_at)},
          {"score_scale", {{"min", 0}, {"max", 100}}},
          {"exercises", report.exercise_ids},
          {"trainees", trainees}};
}

std::string html_escape(const std::string& text) {
  std::string escaped;
  escaped.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': escaped += "&amp;"; break;
      case '<': escaped += "&lt;"; break;
      case '>': escaped += "&gt;"; break;
      case '"': escaped += "&quot;"; break;
      case '\'': escaped += "&#39;"; break;
      default: escaped += c;
    }
  }
  return escaped;
}

}  // namespace lapknot::db
