#include "pages.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "lapknot/db/xapi.hpp"

namespace lapknot::web::pages {

namespace {

using db::html_escape;

// A cohort as a path segment of a link: percent-encoded, then safe in a quoted attribute.
std::string cohort_path(const std::string& cohort) { return "/cohorts/" + html_escape(db::percent_encode(cohort)); }

constexpr const char* kStyle = R"css(
body{font-family:system-ui,sans-serif;margin:0;color:#222}
header{background:#234;color:#fff;padding:.5rem 1.5rem;display:flex;gap:1.5rem;align-items:center}
header a{color:#fff}header form{margin-left:auto}main{padding:1rem 1.5rem;max-width:72rem}
h1{font-size:1.4rem}h2{font-size:1.15rem;margin-top:1.5rem;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.5rem 0 1rem}th,td{border:1px solid #ccc;padding:.2rem .5rem;text-align:right}
th:first-child,td:first-child{text-align:left}td.text{text-align:left}
.proficient,.pass{background:#d8f0d8}.open{background:#fff6d0}.locked,.not-started{color:#888}.fail{background:#f8dede}
.curves{display:flex;flex-wrap:wrap;gap:1rem}.curve{font-size:.8rem}svg text{font-size:10px;fill:#444}
.meta{color:#666;font-size:.85rem}.message{background:#fff6d0;padding:.5rem;border:1px solid #db3}
form.review label{display:inline-block;margin:.2rem .8rem .2rem 0}form.review input[type=number]{width:4rem}
@media print{header{display:none}}
)css";

std::string fixed(double value, int decimals = 1) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

std::string status_class(const std::string& status) {
  std::string text = status;
  std::replace(text.begin(), text.end(), ' ', '-');
  return text;
}

// "2026-12-12 07:30", UTC to the minute.
std::string when(db::TimePoint time) {
  std::string text = db::format_timestamp(time).substr(0, 16);
  text[10] = ' ';
  return text;
}

std::string csrf_field(const Viewer& viewer) {
  return "<input type='hidden' name='csrf' value='" + html_escape(viewer.csrf) + "'>";
}

std::string nav(const Viewer& viewer) {
  std::ostringstream out;
  out << "<header><strong>lapknot</strong>";
  if (viewer.role != db::Role::kTrainee) out << "<a href='/review'>attempts</a><a href='/cohorts'>cohorts</a>";
  if (viewer.role == db::Role::kAdmin) out << "<a href='/audit'>audit log</a>";
  out << "<span>" << html_escape(viewer.name) << " (" << db::to_string(viewer.role) << ")</span>"
      << "<form method='post' action='/logout'>" << csrf_field(viewer) << "<button>log out</button></form></header>";
  return out.str();
}

std::string document(const Viewer* viewer, const std::string& title, const std::string& body) {
  return "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>" + html_escape(title) +
         " - lapknot</title><style>" + kStyle + "</style></head><body>" + (viewer ? nav(*viewer) : "") + "<main>" +
         body + "</main></body></html>\n";
}

// The rubric's reasons for the score (score_breakdown.reasons), "-" when it gave none.
std::string reasons_text(const nlohmann::json& breakdown) {
  if (!breakdown.is_object() || !breakdown.contains("reasons") || !breakdown["reasons"].is_array() ||
      breakdown["reasons"].empty()) {
    return "-";
  }
  std::string text;
  for (const auto& reason : breakdown["reasons"]) {
    if (!text.empty()) text += "; ";
    text += reason.is_string() ? reason.get<std::string>() : reason.dump();
  }
  return text;
}

const nlohmann::json& effective_breakdown(const db::Attempt& a) {
  return a.rescores.empty() ? a.record.score_breakdown : a.rescores.back().score_breakdown;
}

std::string score_cell(const db::Attempt& a) {
  return "<td class='" + std::string(a.effective_passed() ? "pass" : "fail") + "'>" + fixed(a.effective_score()) +
         (a.effective_passed() ? " pass" : " fail") + (a.override_score ? " (overridden)" : "") + "</td>";
}

std::string json_cell(const nlohmann::json& value) {
  if (value.is_null()) return db::kNotMeasuredText;  // a metric not measured (never shown as 0)
  if (value.is_string()) return html_escape(value.get<std::string>());
  if (value.is_number_float()) return fixed(value.get<double>(), 3);
  return html_escape(value.dump());
}

// The rubric's criteria: each metric against its target, and whether it was met; then the
// conditions that zero the score, and whether one held (a zero condition's "passed" is "it held").
std::string criteria_table(const nlohmann::json& breakdown) {
  std::ostringstream out;
  out << "<table id='criteria'><tr><th>criterion</th><th>value</th><th>target</th><th>met</th></tr>";
  for (const char* group : {"criteria", "zero_conditions"}) {
    if (!breakdown.contains(group) || !breakdown[group].is_array()) continue;
    const bool zeroing = std::string(group) == "zero_conditions";
    for (const auto& c : breakdown[group]) {
      if (!c.is_object()) continue;
      const bool held = c.value("passed", false);
      const bool good = zeroing ? !held : held;
      out << "<tr><td>" << html_escape(c.value("metric", std::string("?"))) << "</td><td>"
          << (c.contains("value") ? json_cell(c["value"]) : "-") << " " << html_escape(c.value("unit", std::string()))
          << "</td><td>" << (zeroing ? "score zero if " : "") << html_escape(c.value("op", std::string())) << " "
          << (c.contains("threshold") ? json_cell(c["threshold"]) : "-") << "</td><td class='"
          << (good ? "pass'>" : "fail'>") << (zeroing ? (held ? "no: zeroed" : "yes") : (held ? "yes" : "no"))
          << "</td></tr>";
    }
  }
  out << "</table>";
  return out.str();
}

std::string metrics_table(const nlohmann::json& metrics) {
  std::ostringstream out;
  out << "<table id='metrics'><tr><th>metric</th><th>value</th><th>unit</th></tr>";
  for (const auto& [name, metric] : metrics.items()) {
    out << "<tr><td>" << html_escape(name) << "</td><td>" << json_cell(metric["value"]) << "</td><td class='text'>"
        << html_escape(metric["unit"].get<std::string>()) << "</td></tr>";
  }
  out << "</table>";
  return out.str();
}

// The throws in the order they were tied (the attempt's throw_sequence_json): when each formed,
// its sense and wraps, and, where the crossing tracker followed it (issue 23: "tracked"), the hand
// that wrapped, whether it was laid down (and when) or stayed an air knot, and its slips. An
// attempt stored before the tracker shows "-" in those columns; a value of another kind is shown
// as it is stored.
std::string throws_list(const nlohmann::json& throws) {
  if (!throws.is_array() || throws.empty()) return "<p>No throws recognised.</p>";
  const auto cell = [](const nlohmann::json& item, const char* key) {
    return item.contains(key) && !item[key].is_null() ? json_cell(item[key]) : std::string("-");
  };
  std::ostringstream out;
  out << "<table id='throws'><tr><th>throw</th><th>formed (s)</th><th>sense</th><th>wraps</th><th>hand</th>"
         "<th>laid down</th><th>slipped</th></tr>";
  int number = 0;
  for (const auto& item : throws) {
    out << "<tr><td>" << ++number << "</td>";
    if (!item.is_object()) {
      out << "<td colspan='6'>" << json_cell(item) << "</td></tr>";
      continue;
    }
    const bool tracked = item.value("tracked", false);
    out << "<td>" << cell(item, item.contains("formed_at") ? "formed_at" : "time") << "</td><td>" << cell(item, "sense")
        << "</td><td>" << cell(item, "wraps") << "</td>";
    if (!tracked) {
      out << "<td>-</td><td>-</td><td>-</td></tr>";
      continue;
    }
    const bool air = item.value("air_knot", false);
    const int slips = item.value("slips", 0);
    out << "<td>" << cell(item, "hand") << "</td>";
    if (air) {
      out << "<td class='fail'>no: air knot</td>";
    } else {
      out << "<td class='pass'>at " << cell(item, "laid_at") << " s</td>";
    }
    out << "<td class='" << (slips > 0 ? "fail'>yes" : "pass'>no");
    if (slips > 1) out << " (" << slips << " times)";
    out << "</td></tr>";
  }
  out << "</table>";
  return out.str();
}

std::string reviews_section(const std::vector<db::Review>& reviews) {
  std::ostringstream out;
  out << "<h2>Reviews</h2>";
  if (reviews.empty()) return out.str() + "<p>Not reviewed yet.</p>";
  out << "<table id='reviews'><tr><th>when</th><th>instructor</th><th>OSATS (of 35)</th>";
  for (const char* item : db::kOsatsItemNames) out << "<th>" << item << "</th>";
  out << "<th>comment</th><th>override</th><th>reason</th></tr>";
  for (const auto& r : reviews) {
    out << "<tr><td>" << when(r.created_at) << "</td><td>" << html_escape(r.instructor_name) << "</td><td>"
        << (r.osats ? std::to_string(r.osats_total()) : "-") << "</td>";
    for (int i = 0; i < db::kOsatsItems; ++i) {
      out << "<td>" << (r.osats ? std::to_string((*r.osats)[static_cast<std::size_t>(i)]) : "-") << "</td>";
    }
    out << "<td class='text'>" << html_escape(r.comment) << "</td><td>"
        << (r.override_score ? fixed(*r.override_score) : "-") << "</td><td class='text'>"
        << html_escape(r.override_reason) << "</td></tr>";
  }
  out << "</table>";
  return out.str();
}

std::string review_form(const Viewer& viewer, db::Id attempt_id) {
  std::ostringstream out;
  out << "<h2>Review this attempt</h2><form class='review' method='post' action='/attempts/" << attempt_id
      << "/review'>" << csrf_field(viewer)
      << "<p class='meta'>OSATS global rating scale, each item 1 (poor) to 5 (excellent): all seven or none.</p>";
  for (int i = 0; i < db::kOsatsItems; ++i) {
    out << "<label>" << db::kOsatsItemNames[static_cast<std::size_t>(i)] << " <input type='number' min='1' max='5' name='osats_"
        << i + 1 << "'></label>";
  }
  out << "<p><label>comment <input type='text' name='comment' size='60'></label></p>"
      << "<p><label>override score (0-100) <input type='number' min='0' max='100' step='0.1' name='override'></label>"
      << "<label>reason for the override <input type='text' name='reason' size='50'></label></p>"
      << "<p class='meta'>An override changes the score people see, never the computed score or the pass.</p>"
      << "<button>save review</button></form>";
  return out.str();
}

std::string rescore_form(const Viewer& viewer, db::Id attempt_id) {
  std::ostringstream out;
  out << "<h2>Rescore this attempt</h2><form class='rescore' method='post' action='/attempts/" << attempt_id
      << "/rescore'>" << csrf_field(viewer)
      << "<p class='meta'>Replays the recording and scores it under the exercise's rubric as the server's curriculum "
         "has it now (once per rubric version). The scores above stay; the new one is added and becomes the "
         "effective score unless an override applies.</p><button>rescore with the current rubric</button></form>";
  return out.str();
}

std::string audit_table(const std::vector<db::AuditEntry>& entries) {
  std::ostringstream out;
  out << "<table id='audit'><tr><th>when (UTC)</th><th>user</th><th>action</th><th>attempt</th><th>detail</th></tr>";
  for (const auto& e : entries) {
    out << "<tr><td>" << db::format_timestamp(e.at) << "</td><td>" << html_escape(e.user_name.empty() ? "-" : e.user_name)
        << "</td><td class='text'>" << db::to_string(e.action) << "</td><td>"
        << (e.attempt_id ? "<a href='/attempts/" + std::to_string(*e.attempt_id) + "'>" + std::to_string(*e.attempt_id) + "</a>"
                         : "-")
        << "</td><td class='text'>" << html_escape(e.detail) << "</td></tr>";
  }
  out << "</table>";
  return out.str();
}

// CUSUM of failures per attempt against an acceptable failure rate (0.2): each failure adds 0.8,
// each pass takes 0.2 away. A curve that keeps falling is a trainee failing less than one attempt
// in five; a rising one fails more often.
constexpr double kAcceptableFailureRate = 0.2;

std::string cusum_svg(const db::CohortReport& report, std::size_t exercise) {
  std::vector<std::vector<double>> curves;
  double low = 0, high = 1;
  std::size_t longest = 1;
  for (const auto& trainee : report.trainees) {
    std::vector<double> sums{0.0};
    for (const auto& point : trainee.exercises[exercise].curve) {
      sums.push_back(sums.back() + (point.passed ? -kAcceptableFailureRate : 1.0 - kAcceptableFailureRate));
    }
    for (double s : sums) low = std::min(low, s), high = std::max(high, s);
    longest = std::max(longest, sums.size() - 1);
    curves.push_back(std::move(sums));
  }
  const double width = 260, height = 140, left = 30, right = 8, top = 8, bottom = 18;
  const auto x_of = [&](std::size_t i) { return left + double(i) / double(longest) * (width - left - right); };
  const auto y_of = [&](double s) { return top + (height - top - bottom) * (high - s) / (high - low); };
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << width << "' height='" << height
      << "' role='img' class='cusum'><title>CUSUM of failures: " << html_escape(report.exercise_ids[exercise])
      << "</title><line x1='" << left << "' x2='" << width - right << "' y1='" << fixed(y_of(0)) << "' y2='"
      << fixed(y_of(0)) << "' stroke='#999'/><text x='" << left - 4 << "' y='" << fixed(y_of(0) + 3)
      << "' text-anchor='end'>0</text>";
  static constexpr const char* kColours[] = {"#36c", "#c63", "#393", "#939", "#963", "#399"};
  for (std::size_t t = 0; t < curves.size(); ++t) {
    svg << "<polyline fill='none' stroke-width='1.5' stroke='" << kColours[t % 6] << "' points='";
    for (std::size_t i = 0; i < curves[t].size(); ++i) svg << fixed(x_of(i)) << ',' << fixed(y_of(curves[t][i])) << ' ';
    svg << "'><title>" << html_escape(report.trainees[t].trainee.display_name) << "</title></polyline>";
  }
  svg << "<text x='" << width - right << "' y='" << height - 4 << "' text-anchor='end'>attempt " << longest
      << "</text></svg>";
  return svg.str();
}

// A metric per attempt, one line per trainee, the target as a dashed line: y spans the values and
// the target.
std::string metric_svg(const MetricChart& chart) {
  double low = chart.target.value_or(0.0), high = chart.target.value_or(1.0);
  std::size_t longest = 1;
  for (const auto& [name, values] : chart.series) {
    for (double v : values) low = std::min(low, v), high = std::max(high, v);
    longest = std::max(longest, values.size());
  }
  if (high - low < 1e-9) high = low + 1.0;
  const double pad = 0.05 * (high - low);
  low -= pad, high += pad;
  const double width = 260, height = 140, left = 40, right = 8, top = 8, bottom = 18;
  const auto x_of = [&](std::size_t i) {
    return left + (longest <= 1 ? 0.5 : double(i) / double(longest - 1)) * (width - left - right);
  };
  const auto y_of = [&](double v) { return top + (height - top - bottom) * (high - v) / (high - low); };
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << width << "' height='" << height
      << "' role='img' class='metric-chart'><title>" << html_escape(chart.metric) << " per attempt: "
      << html_escape(chart.exercise_id) << "</title>";
  for (double v : {low + pad, high - pad}) {
    svg << "<text x='" << left - 4 << "' y='" << fixed(y_of(v) + 3) << "' text-anchor='end'>" << fixed(v, 2) << "</text>";
  }
  if (chart.target) {
    svg << "<line x1='" << left << "' x2='" << width - right << "' y1='" << fixed(y_of(*chart.target)) << "' y2='"
        << fixed(y_of(*chart.target)) << "' stroke='#c33' stroke-dasharray='4 3'><title>target " << html_escape(chart.op)
        << " " << fixed(*chart.target, 3) << "</title></line>";
  }
  static constexpr const char* kColours[] = {"#36c", "#c63", "#393", "#939", "#963", "#399"};
  std::size_t t = 0;
  for (const auto& [name, values] : chart.series) {
    svg << "<polyline fill='none' stroke-width='1.5' stroke='" << kColours[t++ % 6] << "' points='";
    for (std::size_t i = 0; i < values.size(); ++i) svg << fixed(x_of(i)) << ',' << fixed(y_of(values[i])) << ' ';
    svg << "'><title>" << html_escape(name) << "</title></polyline>";
  }
  svg << "<text x='" << width - right << "' y='" << height - 4 << "' text-anchor='end'>attempt " << longest
      << "</text></svg>";
  return svg.str();
}

// A tick step of 1, 2 or 5 times a power of ten giving at most about six ticks over `span`.
double tick_step(double span) {
  const double raw = span / 6.0;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * power >= raw) return m * power;
  }
  return 10.0 * power;
}

// Every instrument's tip path in the scene's frame W, projected on x and the given axis (1: y,
// from above; 2: z, from the side), on one plot with one scale on both axes (mm), ticks and a
// grid. `scene`: the ports too (where the tips are relative to the trocars); else only the tips,
// filling the plot (the work area). A tick's text is its value at its pixel (class tick-x /
// tick-y), so a reader (and the test) can map any drawn point back to mm. At most about 600
// points per instrument (every n-th, and the last).
std::string tool_paths_svg(const std::vector<ToolPath>& paths, int axis, bool scene) {
  const auto a = static_cast<std::size_t>(axis);
  double x_low = 0, x_high = 0, v_low = 0, v_high = 0;
  bool first = true;
  const auto extend = [&](const std::array<double, 3>& p) {
    if (first) x_low = x_high = p[0], v_low = v_high = p[a], first = false;
    x_low = std::min(x_low, p[0]), x_high = std::max(x_high, p[0]);
    v_low = std::min(v_low, p[a]), v_high = std::max(v_high, p[a]);
  };
  for (const auto& path : paths) {
    if (scene) extend(path.port_mm);
    for (const auto& p : path.points_mm) extend(p);
  }
  const double step = tick_step(std::max({x_high - x_low, v_high - v_low, 1.0}));
  x_low = std::floor(x_low / step) * step, v_low = std::floor(v_low / step) * step;
  const double x_span = std::max(std::ceil(x_high / step) * step - x_low, step);
  const double v_span = std::max(std::ceil(v_high / step) * step - v_low, step);
  const double most_wide = 420, most_high = 300, left = 48, top = 10, bottom = 36, right = 10;
  const double scale = std::min(most_wide / x_span, most_high / v_span);  // pixels per mm, both axes
  const double wide = x_span * scale, high = v_span * scale;
  const auto px = [&](double x) { return left + (x - x_low) * scale; };
  const auto py = [&](double v) { return top + high - (v - v_low) * scale; };
  const char* axis_name = axis == 1 ? "y" : "z";
  const int decimals = step < 1 ? 1 : 0;
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << fixed(left + wide + right, 0) << "' height='"
      << fixed(top + high + bottom, 0) << "' role='img' class='tool-paths' data-axis='" << axis_name << "' data-view='"
      << (scene ? "scene" : "tips") << "'><title>tool paths, x and " << axis_name << " in mm, scene frame</title>";
  for (double t = 0; t <= x_span + 1e-9; t += step) {
    const double gx = px(x_low + t);
    svg << "<line x1='" << fixed(gx, 2) << "' x2='" << fixed(gx, 2) << "' y1='" << top << "' y2='" << fixed(top + high, 2)
        << "' stroke='#eee'/><text class='tick-x' x='" << fixed(gx, 2) << "' y='" << fixed(top + high + 14, 2)
        << "' text-anchor='middle'>" << fixed(x_low + t, decimals) << "</text>";
  }
  for (double t = 0; t <= v_span + 1e-9; t += step) {
    const double gy = py(v_low + t);
    svg << "<line x1='" << left << "' x2='" << fixed(left + wide, 2) << "' y1='" << fixed(gy, 2) << "' y2='" << fixed(gy, 2)
        << "' stroke='#eee'/><text class='tick-y' x='" << left - 4 << "' y='" << fixed(gy, 2)
        << "' text-anchor='end' dominant-baseline='middle'>" << fixed(v_low + t, decimals) << "</text>";
  }
  svg << "<rect x='" << left << "' y='" << top << "' width='" << fixed(wide, 2) << "' height='" << fixed(high, 2)
      << "' fill='none' stroke='#999'/><text x='" << fixed(left + wide / 2, 2) << "' y='" << fixed(top + high + 30, 2)
      << "' text-anchor='middle'>x (mm)</text><text x='12' y='" << fixed(top + high / 2, 2)
      << "' text-anchor='middle' transform='rotate(-90 12 " << fixed(top + high / 2, 2) << ")'>" << axis_name
      << " (mm)</text>";
  static constexpr const char* kColours[] = {"#36c", "#c63", "#393", "#939"};
  std::size_t colour = 0;
  for (const auto& path : paths) {
    const char* stroke = kColours[colour++ % 4];
    const std::size_t every = std::max<std::size_t>(1, path.points_mm.size() / 600);
    svg << "<polyline class='tool-path' data-instrument='" << html_escape(path.instrument) << "' fill='none' stroke='"
        << stroke << "' stroke-width='1' points='";
    for (std::size_t i = 0; i < path.points_mm.size(); i += every) {
      svg << fixed(px(path.points_mm[i][0]), 2) << ',' << fixed(py(path.points_mm[i][a]), 2) << ' ';
    }
    if (!path.points_mm.empty() && (path.points_mm.size() - 1) % every != 0) {
      svg << fixed(px(path.points_mm.back()[0]), 2) << ',' << fixed(py(path.points_mm.back()[a]), 2);
    }
    svg << "'><title>" << html_escape(path.instrument) << " tip path</title></polyline>";
    if (scene) {
      svg << "<circle class='port' data-instrument='" << html_escape(path.instrument) << "' cx='"
          << fixed(px(path.port_mm[0]), 2) << "' cy='" << fixed(py(path.port_mm[a]), 2) << "' r='4' fill='" << stroke
          << "'><title>" << html_escape(path.instrument) << " port</title></circle>";
    }
    const double legend_y = top + 14.0 * static_cast<double>(colour);
    svg << "<line x1='" << left + 6 << "' x2='" << left + 20 << "' y1='" << legend_y - 4 << "' y2='" << legend_y - 4
        << "' stroke='" << stroke << "' stroke-width='2'/><text class='legend' x='" << left + 24 << "' y='" << legend_y
        << "'>" << html_escape(path.instrument) << "</text>";
  }
  svg << "</svg>";
  return svg.str();
}

}  // namespace

std::string login(const std::string& csrf, const std::string& next, const std::string& message) {
  std::ostringstream body;
  body << "<h1>Log in to lapknot</h1>";
  if (!message.empty()) body << "<p class='message' id='message'>" << html_escape(message) << "</p>";
  body << "<form method='post' action='/login'><input type='hidden' name='csrf' value='" << html_escape(csrf)
       << "'><input type='hidden' name='next' value='" << html_escape(next) << "'>"
       << "<p><label>user <input type='text' name='user' autocomplete='username' required></label></p>"
       << "<p><label>password <input type='password' name='password' autocomplete='current-password' required></label></p>"
       << "<button>log in</button></form>";
  return document(nullptr, "log in", body.str());
}

std::string error(const Viewer* viewer, int status, const std::string& message) {
  return document(viewer, "error " + std::to_string(status),
                  "<h1>" + std::to_string(status) + "</h1><p id='message'>" + html_escape(message) + "</p>");
}

std::string trainee(const Viewer& viewer, const db::TraineeSummary& summary, const std::vector<db::Attempt>& attempts) {
  const auto& t = summary.trainee;
  std::ostringstream body;
  body << "<h1>" << html_escape(t.display_name) << "</h1><p class='meta'>trainee #" << t.id << ", cohort "
       << html_escape(t.cohort) << (t.external_id ? ", " + html_escape(*t.external_id) : "")
       << ". Scores are effective scores 0-100 (an instructor's override, else the latest rescore).</p>"
       << "<h2>Exercises</h2><table id='exercises'><tr><th>exercise</th><th>status</th><th>attempts</th><th>passes</th>"
          "<th>attempts to proficiency</th><th>best</th><th>latest</th></tr>";
  for (const auto& row : summary.exercises) {
    const std::string status = db::status_text(row);
    body << "<tr><td>" << html_escape(row.exercise_id) << "</td><td class='" << status_class(status) << "'>" << status
         << "</td><td>" << row.attempts << "</td><td>" << row.passes << "</td><td>"
         << (row.attempts_to_proficiency ? std::to_string(*row.attempts_to_proficiency) : "-") << "</td><td>"
         << (row.best_score ? fixed(*row.best_score) : "-") << "</td><td>"
         << (row.latest_score ? fixed(*row.latest_score) : "-") << "</td></tr>";
  }
  body << "</table><h2>Learning curves</h2><p class='meta'>Score per attempt in order; filled dots are passes.</p>"
       << "<div class='curves'>";
  for (const auto& row : summary.exercises) {
    if (!row.curve.empty()) {
      body << "<div class='curve'><div>" << html_escape(row.exercise_id) << "</div>" << db::learning_curve_svg(row)
           << "</div>";
    }
  }
  body << "</div><h2>Attempts</h2><table id='attempts'><tr><th>attempt</th><th>exercise</th><th>ended (UTC)</th>"
          "<th>score</th><th>knot</th><th>why</th></tr>";
  for (const auto& a : attempts) {
    body << "<tr><td><a href='/attempts/" << a.id << "'>" << a.id << "</a></td><td>" << html_escape(a.record.exercise_id)
         << "</td><td>" << when(a.record.ended_at) << "</td>" << score_cell(a) << "<td>"
         << html_escape(std::string(to_string(a.record.knot_type))) << "</td><td class='text'>" << html_escape(reasons_text(effective_breakdown(a)))
         << "</td></tr>";
  }
  body << "</table>";
  return document(&viewer, t.display_name, body.str());
}

// How the attempt ended (schema version 7), in the trainee's words.
std::string status_line(const db::AttemptRecord& r) {
  switch (r.status) {
    case db::AttemptStatus::kComplete: return "Status: complete.";
    case db::AttemptStatus::kIncomplete:
      return "Status: incomplete (" + html_escape(r.status_reason) + "): counted as not passed.";
    case db::AttemptStatus::kInvalid:
      return "Status: invalid (" + html_escape(r.status_reason) +
             "): stopped by the simulator, not counted for or against proficiency.";
  }
  return "";
}

std::string attempt(const Viewer& viewer, const db::Trainee& trainee, const db::Attempt& a,
                    const std::vector<db::Review>& reviews, const std::vector<db::AuditEntry>& audit, bool can_review,
                    bool rescores, bool pictures, const std::vector<ToolPath>& tool_paths, const std::string& message) {
  const auto& r = a.record;
  std::ostringstream body;
  body << "<h1>Attempt " << a.id << ": " << html_escape(r.exercise_id) << "</h1>";
  if (!message.empty()) body << "<p class='message' id='message'>" << html_escape(message) << "</p>";
  body << "<p>by <a href='/trainees/" << trainee.id << "'>" << html_escape(trainee.display_name) << "</a> (cohort "
       << html_escape(trainee.cohort) << "), " << when(r.started_at) << " to " << when(r.ended_at) << " UTC</p>"
       << "<p id='status'>" << status_line(r) << "</p>"
       << "<table id='score'><tr><th>score</th><th>value</th><th>pass</th><th>rubric</th></tr>"
       << "<tr><td>recorded</td><td>" << fixed(r.score) << "</td><td>" << (r.passed ? "yes" : "no") << "</td><td>"
       << html_escape(r.rubric_version) << "</td></tr>";
  for (const auto& s : a.rescores) {
    body << "<tr><td>rescored " << when(s.scored_at) << "</td><td>" << fixed(s.score) << "</td><td>"
         << (s.passed ? "yes" : "no") << "</td><td>" << html_escape(s.rubric_version) << "</td></tr>";
  }
  if (a.override_score) body << "<tr><td>overridden</td><td>" << fixed(*a.override_score) << "</td><td>-</td><td>-</td></tr>";
  body << "<tr><td><strong>effective</strong></td>" << score_cell(a) << "<td>" << (a.effective_passed() ? "yes" : "no")
       << "</td><td>" << html_escape(a.effective_rubric_version()) << "</td></tr></table>"
       << "<p id='reasons'>Why: " << html_escape(reasons_text(effective_breakdown(a))) << "</p>"
       << "<h2>Metrics against the rubric's targets</h2>" << criteria_table(effective_breakdown(a))
       << "<h2>The knot: " << html_escape(std::string(to_string(r.knot_type))) << "</h2>" << throws_list(r.throw_sequence);
  if (pictures) {
    body << "<p class='pictures'>";
    for (const char* view : {"top", "side"}) {
      body << "<img src='/attempts/" << a.id << "/pictures/" << view << ".png' width='400' height='300' alt='the final knot, "
           << view << " view'>";
    }
    body << "</p>";
  }
  if (!tool_paths.empty()) {
    body << "<h2>Tool paths</h2><p class='meta'>Each instrument's tip over the attempt in the scene's frame (the frame "
            "the scene places the pad and the trocars in; z up), in mm, one scale on both axes of a plot: from above "
            "(x, y) and from the side (x, z); first with the ports (the trocars' pivots, as dots), then the work "
            "area (the tips only, larger).</p>";
    for (const bool scene : {true, false}) {
      body << "<div class='curves'>";
      for (const auto& [view, axis] : {std::pair{"from above", 1}, std::pair{"from the side", 2}}) {
        body << "<div class='curve'><div>" << view << (scene ? ", with the ports" : ", the work area") << "</div>"
             << tool_paths_svg(tool_paths, axis, scene) << "</div>";
      }
      body << "</div>";
    }
  }
  body << "<details><summary>All " << r.metrics.size() << " metrics</summary>" << metrics_table(r.metrics)
       << "</details>" << reviews_section(reviews);
  if (can_review) body << review_form(viewer, a.id);
  if (can_review && rescores) body << rescore_form(viewer, a.id);
  if (!audit.empty()) body << "<h2>Changes</h2>" << audit_table(audit);
  return document(&viewer, "attempt " + std::to_string(a.id), body.str());
}

std::string review_queue(const Viewer& viewer, const std::vector<AttemptRow>& rows) {
  std::ostringstream body;
  body << "<h1>Attempts to review</h1><p class='meta'>" << rows.size()
       << " attempts of your cohorts, those not yet reviewed first, newest first.</p>"
       << "<table id='queue'><tr><th>attempt</th><th>trainee</th><th>cohort</th><th>exercise</th><th>ended (UTC)</th>"
          "<th>score</th><th>reviewed</th></tr>";
  for (const auto& row : rows) {
    const auto& a = row.attempt;
    body << "<tr><td><a href='/attempts/" << a.id << "'>" << a.id << "</a></td><td><a href='/trainees/"
         << a.record.trainee_id << "'>" << html_escape(row.trainee_name) << "</a></td><td>" << html_escape(row.cohort)
         << "</td><td>" << html_escape(a.record.exercise_id) << "</td><td>" << when(a.record.ended_at) << "</td>"
         << score_cell(a) << "<td>" << (row.reviewed ? "yes" : "no") << "</td></tr>";
  }
  body << "</table>";
  return document(&viewer, "attempts", body.str());
}

std::string cohorts(const Viewer& viewer, const std::vector<CohortRow>& rows) {
  std::ostringstream body;
  body << "<h1>Cohorts</h1><table id='cohorts'><tr><th>cohort</th><th>trainees</th><th>attempts</th></tr>";
  for (const auto& row : rows) {
    body << "<tr><td><a href='" << cohort_path(row.cohort) << "'>" << html_escape(row.cohort) << "</a></td><td>"
         << row.trainees << "</td><td>" << row.attempts << "</td></tr>";
  }
  body << "</table>";
  return document(&viewer, "cohorts", body.str());
}

std::string cohort(const Viewer& viewer, const db::CohortReport& report, const std::vector<MetricChart>& charts) {
  const std::string link = cohort_path(report.cohort);
  std::ostringstream body;
  body << "<h1>Cohort " << html_escape(report.cohort) << "</h1><p class='meta'>" << report.trainees.size()
       << " trainees, " << report.exercise_ids.size() << " exercises. Export: <a href='" << link
       << "/report.csv'>CSV</a> <a href='" << link << "/report.json'>JSON</a> <a href='" << link
       << "/report.xapi.json'>xAPI</a> <a href='" << link << "/report.html'>printable report</a></p>"
       << "<h2>Proficiency</h2><table id='matrix'><tr><th>trainee</th>";
  for (const auto& exercise : report.exercise_ids) body << "<th>" << html_escape(exercise) << "</th>";
  body << "</tr>";
  for (const auto& t : report.trainees) {
    body << "<tr><td><a href='/trainees/" << t.trainee.id << "'>" << html_escape(t.trainee.display_name) << "</a></td>";
    for (const auto& row : t.exercises) {
      const std::string status = db::status_text(row);
      body << "<td class='" << status_class(status) << "'>" << status;
      if (row.attempts_to_proficiency) body << " after " << *row.attempts_to_proficiency;
      body << " (" << row.passes << "/" << row.attempts << ")</td>";
    }
    body << "</tr>";
  }
  body << "</table><h2>Best score per trainee</h2>" << db::distribution_svg(report)
       << "<h2>CUSUM of failures</h2><p class='meta'>Per exercise and trainee: each failed attempt adds "
       << fixed(1.0 - kAcceptableFailureRate) << ", each pass takes " << fixed(kAcceptableFailureRate)
       << " away (an acceptable failure rate of " << fixed(kAcceptableFailureRate * 100, 0)
       << "%): a falling curve is a trainee doing better than that. Hover a curve for the name.</p><div class='curves'>";
  for (std::size_t e = 0; e < report.exercise_ids.size(); ++e) {
    body << "<div class='curve'><div>" << html_escape(report.exercise_ids[e]) << "</div>" << cusum_svg(report, e)
         << "</div>";
  }
  body << "</div><h2>Metrics against the rubric's targets</h2><p class='meta'>Each criterion's metric per attempt, "
          "a line per trainee (hover for the name); dashed: the target.</p><div class='curves'>";
  for (const auto& chart : charts) {
    body << "<div class='curve'><div>" << html_escape(chart.exercise_id) << ": " << html_escape(chart.metric)
         << (chart.unit.empty() ? "" : " (" + html_escape(chart.unit) + ")")
         << (chart.target ? ", target " + html_escape(chart.op) + " " + fixed(*chart.target, 3) : "") << "</div>"
         << metric_svg(chart) << "</div>";
  }
  body << "</div>";
  return document(&viewer, "cohort " + report.cohort, body.str());
}

std::string audit(const Viewer& viewer, const std::vector<db::AuditEntry>& entries) {
  return document(&viewer, "audit log",
                  "<h1>Audit log</h1><p class='meta'>Newest first: logins, refused logins, logouts, reviews, rescores "
                  "and users added.</p>" + audit_table(entries));
}

}  // namespace lapknot::web::pages
