// The cohort report as one self-contained HTML file: inline CSS, inline SVG plots drawn here (no
// scripts, no external fonts or images), so it can be mailed or archived as is. Every piece of
// user text (names, cohorts, exercise ids) goes through html_escape.
//
// Plots: per trainee and exercise a learning curve (effective score per attempt, passes filled);
// per exercise the cohort distribution of each trainee's best score as a dot plot over a box
// (quartiles, median line).
#include <algorithm>
#include <cstdio>
#include <ostream>
#include <sstream>

#include "lapknot/db/report.hpp"

namespace lapknot::db {

namespace {

constexpr const char* kStyle = R"css(
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:2rem;color:#222;max-width:70rem}
h1{font-size:1.5rem}h2{font-size:1.2rem;margin-top:2rem;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.5rem 0 1rem}th,td{border:1px solid #ccc;padding:.25rem .5rem;text-align:right}
th:first-child,td:first-child{text-align:left}
.proficient{background:#d8f0d8}.open{background:#fff6d0}.locked,.not-started{color:#888}
.curves{display:flex;flex-wrap:wrap;gap:1rem}.curve{font-size:.8rem}
svg text{font-size:10px;fill:#444}.meta{color:#666;font-size:.85rem}
)css";

std::string fixed(double value, int decimals = 1) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

std::string css_class(const ExerciseSummary& row) {
  std::string text = status_text(row);
  std::replace(text.begin(), text.end(), ' ', '-');
  return text;
}

// Plot frame shared by both plots: y is a score from 0 to 100.
struct Frame {
  double width, height, left = 30, right = 8, top = 8, bottom = 20;
  double y_of(double score) const { return top + (height - top - bottom) * (1.0 - score / 100.0); }
  double plot_width() const { return width - left - right; }
};

void score_axis(std::ostream& svg, const Frame& f) {
  for (double score : {0.0, 50.0, 100.0}) {
    svg << "<line x1='" << f.left << "' x2='" << f.width - f.right << "' y1='" << fixed(f.y_of(score)) << "' y2='"
        << fixed(f.y_of(score)) << "' stroke='#ddd'/>"
        << "<text x='" << f.left - 4 << "' y='" << fixed(f.y_of(score) + 3) << "' text-anchor='end'>" << score
        << "</text>";
  }
}

}  // namespace

std::string learning_curve_svg(const ExerciseSummary& row) {
  const Frame f{240, 120};
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << f.width << "' height='" << f.height
      << "' role='img'><title>learning curve: " << html_escape(row.exercise_id) << "</title>";
  score_axis(svg, f);
  const std::size_t n = row.curve.size();
  const auto x_of = [&](std::size_t i) { return f.left + (n <= 1 ? 0.5 : double(i) / double(n - 1)) * f.plot_width(); };
  svg << "<polyline fill='none' stroke='#36c' stroke-width='1.5' points='";
  for (std::size_t i = 0; i < n; ++i) svg << fixed(x_of(i)) << ',' << fixed(f.y_of(row.curve[i].score)) << ' ';
  svg << "'/>";
  for (std::size_t i = 0; i < n; ++i) {
    // A guided attempt (issue 31) is an orange dot, its level in the tooltip: the curve is marked by stage.
    const CurvePoint& point = row.curve[i];
    // An invalid attempt (a simulator fault stopped it) is a grey dot: its score is not the trainee's.
    const bool invalid = point.status == AttemptStatus::kInvalid;
    const char* colour = invalid ? "#999" : point.guidance_level > 0 ? "#e80" : "#36c";
    svg << "<circle cx='" << fixed(x_of(i)) << "' cy='" << fixed(f.y_of(point.score)) << "' r='3' stroke='" << colour << "' fill='"
        << (point.passed && !invalid ? colour : "#fff") << "'><title>attempt " << point.attempt_id << ": ";
    if (invalid) {
      svg << "invalid (" << html_escape(point.status_reason) << "), not counted";
    } else {
      svg << fixed(point.score) << (point.passed ? " (pass)" : " (fail)");
      if (point.status == AttemptStatus::kIncomplete) svg << ", incomplete";
    }
    if (point.guidance_level > 0) svg << ", guided at level " << fixed(point.guidance_level);
    svg << "</title></circle>";
  }
  svg << "<text x='" << f.left << "' y='" << f.height - 5 << "'>1</text><text x='" << f.width - f.right << "' y='"
      << f.height - 5 << "' text-anchor='end'>attempt " << n << "</text></svg>";
  return svg.str();
}

namespace {

double quantile(std::vector<double> sorted_values, double q) {
  // Linear interpolation between closest ranks (type 7, the common spreadsheet definition).
  const double position = q * double(sorted_values.size() - 1);
  const auto below = static_cast<std::size_t>(position);
  const std::size_t above = std::min(below + 1, sorted_values.size() - 1);
  return sorted_values[below] + (position - double(below)) * (sorted_values[above] - sorted_values[below]);
}

}  // namespace

std::string distribution_svg(const CohortReport& report) {
  const double column = 90;
  const Frame f{30 + 8 + column * double(std::max<std::size_t>(report.exercise_ids.size(), 1)), 200, 30, 8, 8, 40};
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << f.width << "' height='" << f.height
      << "' role='img'><title>cohort distribution of best scores per exercise</title>";
  score_axis(svg, f);
  for (std::size_t e = 0; e < report.exercise_ids.size(); ++e) {
    const double center = f.left + column * (double(e) + 0.5);
    std::vector<double> best;
    for (const auto& trainee : report.trainees) {
      if (trainee.exercises[e].best_score) best.push_back(*trainee.exercises[e].best_score);
    }
    std::sort(best.begin(), best.end());
    if (!best.empty()) {
      const double q1 = quantile(best, 0.25), median = quantile(best, 0.5), q3 = quantile(best, 0.75);
      svg << "<rect x='" << fixed(center - 18) << "' y='" << fixed(f.y_of(q3)) << "' width='36' height='"
          << fixed(std::max(f.y_of(q1) - f.y_of(q3), 0.5)) << "' fill='#eef' stroke='#99c'/>"
          << "<line x1='" << fixed(center - 18) << "' x2='" << fixed(center + 18) << "' y1='" << fixed(f.y_of(median))
          << "' y2='" << fixed(f.y_of(median)) << "' stroke='#336' stroke-width='2'/>";
      for (std::size_t i = 0; i < best.size(); ++i) {
        // Small deterministic horizontal jitter so equal scores stay visible as separate dots.
        const double jitter = (double(i % 5) - 2.0) * 3.0;
        svg << "<circle cx='" << fixed(center + jitter) << "' cy='" << fixed(f.y_of(best[i])) << "' r='3' fill='#c63'/>";
      }
    }
    svg << "<text x='" << fixed(center) << "' y='" << f.height - 24 << "' text-anchor='middle'>"
        << html_escape(report.exercise_ids[e].substr(0, 14)) << "</text>"
        << "<text x='" << fixed(center) << "' y='" << f.height - 12 << "' text-anchor='middle'>n=" << best.size()
        << "</text>";
  }
  svg << "</svg>";
  return svg.str();
}

void write_html(const CohortReport& report, std::ostream& out) {
  const std::string cohort = html_escape(report.cohort);
  out << "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>lapknot cohort report: " << cohort
      << "</title><style>" << kStyle << "</style></head><body>\n<h1>Cohort " << cohort << "</h1>\n"
      << "<p class='meta'>" << report.trainees.size() << " trainees, " << report.exercise_ids.size()
      << " exercises. Generated " << format_timestamp(report.generated_at) << " from "
      << html_escape(report.database_path)
      << ". Scores are effective scores (instructor override, else latest rescore), 0-100.</p>\n";

  out << "<h2>Proficiency</h2>\n<table><tr><th>trainee</th>";
  for (const auto& exercise : report.exercise_ids) out << "<th>" << html_escape(exercise) << "</th>";
  out << "</tr>\n";
  for (const auto& trainee : report.trainees) {
    out << "<tr><td>" << html_escape(trainee.trainee.display_name) << " (#" << trainee.trainee.id << ")</td>";
    for (const auto& row : trainee.exercises) {
      out << "<td class='" << css_class(row) << "'>" << status_text(row);
      if (row.attempts_to_proficiency) out << " after " << *row.attempts_to_proficiency;
      out << "</td>";
    }
    out << "</tr>\n";
  }
  out << "</table>\n";

  out << "<h2>Cohort distribution (best score per trainee)</h2>\n"
      << "<p class='meta'>Dots: each trainee's best score; box: quartiles; bar: median.</p>\n"
      << distribution_svg(report) << "\n"
      << "<p class='meta'>Learning curves below: score per attempt in order; filled dots are passes, orange dots guided attempts, grey dots invalid attempts (stopped by a simulator fault, not counted).</p>\n";

  for (const auto& trainee : report.trainees) {
    out << "<h2>" << html_escape(trainee.trainee.display_name) << " (#" << trainee.trainee.id;
    if (trainee.trainee.external_id) out << ", " << html_escape(*trainee.trainee.external_id);
    out << ")</h2>\n<table><tr><th>exercise</th><th>status</th><th>attempts</th><th>passes</th>"
           "<th>attempts to proficiency</th><th>best</th><th>latest</th></tr>\n";
    for (const auto& row : trainee.exercises) {
      out << "<tr><td>" << html_escape(row.exercise_id) << "</td><td class='" << css_class(row) << "'>"
          << status_text(row) << "</td><td>" << row.attempts << "</td><td>" << row.passes << "</td><td>"
          << (row.attempts_to_proficiency ? std::to_string(*row.attempts_to_proficiency) : "-") << "</td><td>"
          << (row.best_score ? fixed(*row.best_score) : "-") << "</td><td>"
          << (row.latest_score ? fixed(*row.latest_score) : "-") << "</td></tr>\n";
    }
    out << "</table>\n<div class='curves'>";
    for (const auto& row : trainee.exercises) {
      if (row.curve.empty()) continue;
      out << "<div class='curve'><div>" << html_escape(row.exercise_id) << "</div>" << learning_curve_svg(row)
          << "</div>";
    }
    out << "</div>\n";
  }
  out << "</body></html>\n";
}

}  // namespace lapknot::db
