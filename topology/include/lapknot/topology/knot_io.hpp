#pragma once
// Files in and JSON out for the knot classifier: a thread file is either {"points": [[x,y,z],...]}
// or a simulate RESULT.json {"frames": [{"t": s, "points": [...], ...}, ...], ...}. Every problem
// is a lapknot::InputError naming the file and the JSON path of the bad field.
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lapknot/topology/knot_classify.hpp"
#include "lapknot/topology/knot_throws.hpp"

namespace lapknot::topology {

struct ThreadFrame {
  double time = 0.0;  // s; the frame index when the file gives no "t"
  std::vector<Eigen::Vector3d> points;
  std::vector<std::pair<int, int>> contacts = {};  // link pairs in contact (a RESULT.json's "contacts"), may be empty
};

// The most frames a thread file may hold (issue 28.10; docs/scenes.md, "Limits"): the throw
// tracker classifies each, so the work is bounded by this, the file size cap and
// KnotOptions::max_nodes.
inline constexpr std::size_t kMaxThreadFrames = 100000;

// Parses `text`; `source` names it in errors. 1 to kMaxThreadFrames frames; every frame has at
// least 2 distinct, finite points.
std::vector<ThreadFrame> parse_thread_frames(const std::string& text, const std::string& source);
std::vector<ThreadFrame> load_thread_frames(const std::string& path);

// One JSON object: type, identified, ambiguous, factors, chirality (per factor), factor_details,
// crossings, raw_crossings, writhe, jones (text), jones_coefficients, determinant, vassiliev_v2,
// projection_direction, projection_margin.
std::string knot_report_json(const KnotReport& report, int indent = 2);
// The report of the last frame plus "frames" and, when there are several, "throws", "summary"
// and "notes" from a ThrowTracker run over all of them.
std::string knot_classification_json(const std::vector<ThreadFrame>& frames, int indent = 2);
// The scored throws as an attempt stores them (db: attempts.throw_sequence_json), a JSON array:
// per throw time, wraps, sense, alternates, factor and tracked; a throw the crossing tracker
// followed also has formed_at, hand ("left", "right" or "unknown"), laid_down, laid_at (null for
// an air knot), air_knot and slips (scored_throws in knot_sequence.hpp).
std::string throws_json(std::span<const Throw> throws, int indent = -1);

}  // namespace lapknot::topology
