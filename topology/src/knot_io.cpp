#include "lapknot/topology/knot_io.hpp"

#include <cmath>
#include <cstdint>
#include <sstream>

#include <nlohmann/json.hpp>

#include "lapknot/common/error.hpp"
#include "lapknot/common/json_text.hpp"

namespace lapknot::topology {

namespace {

using nlohmann::json;

constexpr double kMaxCoordinate = 10.0;  // m

std::vector<Eigen::Vector3d> parse_points(const json& value, const std::string& source, const std::string& path) {
  if (!value.is_array()) throw InputError(source, path, "must be an array of [x, y, z] points");
  std::vector<Eigen::Vector3d> points;
  points.reserve(value.size());
  for (std::size_t i = 0; i < value.size(); ++i) {
    const json& p = value[i];
    const std::string here = path + "[" + std::to_string(i) + "]";
    if (!p.is_array() || p.size() != 3) throw InputError(source, here, "must be an array of 3 numbers [x, y, z]");
    Eigen::Vector3d point;
    for (int k = 0; k < 3; ++k) {
      const json& c = p[static_cast<std::size_t>(k)];
      // A thread on a training box lies within metres of the origin; a coordinate of 1e19 m (the
      // fuzzer's) leaves no precision for the links' 1e-4 m and makes the projection's crossings
      // inconsistent.
      if (!c.is_number() || !std::isfinite(c.get<double>()) || std::abs(c.get<double>()) > kMaxCoordinate) {
        throw InputError(source, here + "[" + std::to_string(k) + "]", "must be a number from -10 to 10 (metres)");
      }
      point[k] = c.get<double>();
    }
    points.push_back(point);
  }
  bool distinct = false;
  for (std::size_t i = 1; i < points.size() && !distinct; ++i) distinct = (points[i] - points[0]).norm() > 0.0;
  if (!distinct) throw InputError(source, path, "needs at least 2 distinct points, got " + std::to_string(points.size()) + " point(s)");
  return points;
}

// A frame's optional contact pairs (a simulate RESULT.json writes the simulator's): [[a, b], ...]
// link indices, each in 0 .. link count - 1.
std::vector<std::pair<int, int>> parse_contacts(const json& value, std::size_t node_count, const std::string& source,
                                                const std::string& path) {
  if (!value.is_array()) throw InputError(source, path, "must be an array of [link, link] pairs");
  const auto links = static_cast<std::int64_t>(node_count) - 1;
  std::vector<std::pair<int, int>> pairs;
  for (std::size_t i = 0; i < value.size(); ++i) {
    const json& pair = value[i];
    const std::string here = path + "[" + std::to_string(i) + "]";
    if (!pair.is_array() || pair.size() != 2 || !pair[0].is_number_integer() || !pair[1].is_number_integer()) {
      throw InputError(source, here, "must be two link indices [a, b]");
    }
    const auto a = pair[0].get<std::int64_t>(), b = pair[1].get<std::int64_t>();
    if (a < 0 || b < 0 || a >= links || b >= links) {
      throw InputError(source, here, "link indices must lie in 0.." + std::to_string(links - 1) + ", got [" + std::to_string(a) + ", " +
                                         std::to_string(b) + "]");
    }
    pairs.emplace_back(static_cast<int>(a), static_cast<int>(b));
  }
  return pairs;
}

json polynomial_json(const LaurentPolynomial& p) {
  json coefficients = json::array();
  for (int e = p.min_exponent(); !p.is_zero() && e <= p.max_exponent(); ++e) coefficients.push_back(p.coefficient(e));
  return {{"min_exponent", p.min_exponent()}, {"coefficients", coefficients}};
}

json report_object(const KnotReport& report) {
  json factors = json::array(), chirality = json::array(), details = json::array();
  for (const auto& f : report.factors) {
    factors.push_back(f.name);
    chirality.push_back(f.chirality);
    details.push_back({{"name", f.name}, {"chirality", f.chirality}, {"crossing_number", f.crossing_number}});
  }
  return {{"type", to_string(report.type)},
          {"identified", report.identified},
          {"ambiguous", report.ambiguous},
          {"factors", factors},
          {"chirality", chirality},
          {"factor_details", details},
          {"crossings", report.crossings},
          {"raw_crossings", report.raw_crossings},
          {"writhe", report.writhe},
          {"jones", report.jones_text},
          {"jones_coefficients", polynomial_json(report.jones)},
          {"determinant", report.determinant},
          {"vassiliev_v2", report.vassiliev_v2},
          {"projection_direction",
           {report.projection_direction.x(), report.projection_direction.y(), report.projection_direction.z()}},
          {"projection_margin", report.projection_margin}};
}

}  // namespace

std::vector<ThreadFrame> parse_thread_frames(const std::string& text, const std::string& source) {
  const json root = parse_json_text(text, source);
  if (!root.is_object()) throw InputError(source, "", "expected a JSON object with \"points\" or \"frames\"");
  std::vector<ThreadFrame> frames;
  if (root.contains("frames")) {
    const json& list = root["frames"];
    if (!list.is_array() || list.empty()) throw InputError(source, "frames", "must be a non-empty array of frames");
    if (list.size() > kMaxThreadFrames) {
      throw InputError(source, "frames",
                       "has " + std::to_string(list.size()) + " frames; allowed 1 to " + std::to_string(kMaxThreadFrames));
    }
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string here = "frames[" + std::to_string(i) + "]";
      const json& frame = list[i];
      if (!frame.is_object()) throw InputError(source, here, "must be an object with \"points\"");
      if (!frame.contains("points")) throw InputError(source, here + ".points", "is missing");
      ThreadFrame f;
      f.time = static_cast<double>(i);
      if (frame.contains("t")) {
        if (!frame["t"].is_number() || !std::isfinite(frame["t"].get<double>())) {
          throw InputError(source, here + ".t", "must be a finite number (seconds)");
        }
        f.time = frame["t"].get<double>();
      }
      f.points = parse_points(frame["points"], source, here + ".points");
      if (frame.contains("contacts")) f.contacts = parse_contacts(frame["contacts"], f.points.size(), source, here + ".contacts");
      frames.push_back(std::move(f));
    }
    return frames;
  }
  if (!root.contains("points")) throw InputError(source, "points", "is missing (expected \"points\" or \"frames\")");
  frames.push_back({0.0, parse_points(root["points"], source, "points")});
  return frames;
}

std::vector<ThreadFrame> load_thread_frames(const std::string& path) {
  return parse_thread_frames(read_input_file(path), path);
}

std::string knot_report_json(const KnotReport& report, int indent) { return report_object(report).dump(indent); }

std::string knot_classification_json(const std::vector<ThreadFrame>& frames, int indent) {
  json out = report_object(classify_knot(frames.back().points));
  out["frames"] = frames.size();
  if (frames.size() > 1) {
    ThrowTracker tracker;
    for (const ThreadFrame& f : frames) tracker.add_frame(f.time, f.points);
    json throws = json::array();
    for (const Throw& t : tracker.throws()) {
      throws.push_back({{"t", t.time}, {"wraps", t.wraps}, {"sense", to_string(t.sense)}, {"alternates", t.alternates}, {"factor", t.factor}});
    }
    out["throws"] = throws;
    out["summary"] = tracker.summary();
    out["notes"] = tracker.notes();
  }
  return out.dump(indent);
}

std::string throws_json(std::span<const Throw> throws, int indent) {
  json out = json::array();
  for (const Throw& t : throws) {
    json item = {{"time", t.time}, {"wraps", t.wraps}, {"sense", to_string(t.sense)}, {"alternates", t.alternates}, {"factor", t.factor},
                 {"tracked", t.tracked}};
    if (t.tracked) {
      item["formed_at"] = t.formed_at;
      item["hand"] = t.instrument == 0 ? "left" : t.instrument == 1 ? "right" : "unknown";
      item["laid_down"] = !t.air_knot;
      item["laid_at"] = t.air_knot ? json(nullptr) : json(t.laid_at);
      item["air_knot"] = t.air_knot;
      item["slips"] = t.slips;
    }
    out.push_back(std::move(item));
  }
  return out.dump(indent);
}

}  // namespace lapknot::topology
