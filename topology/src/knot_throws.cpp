#include "lapknot/topology/knot_throws.hpp"

#include <algorithm>
#include <cstdio>

namespace lapknot::topology {

int throw_wraps(const std::string& factor) {
  const std::string base = factor.ends_with('*') ? factor.substr(0, factor.size() - 1) : factor;
  if (base == "3_1") return 1;
  if (base == "5_2") return 2;
  if (base == "7_2") return 3;
  return 0;
}

std::vector<std::string> sorted_factor_names(const KnotReport& report) {
  std::vector<std::string> names;
  for (const auto& f : report.factors) names.push_back(f.name);
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::string> factors_minus(const std::vector<std::string>& a, const std::vector<std::string>& b) {
  std::vector<std::string> out;
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  return out;
}

ThrowSense throw_sense(const std::string& factor) { return factor.ends_with('*') ? ThrowSense::kLeft : ThrowSense::kRight; }

namespace {

std::string time_text(double t) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3f s", t);
  return buffer;
}

}  // namespace

ThrowTracker::ThrowTracker(ThrowTrackerOptions options) : options_(std::move(options)) {}

bool ThrowTracker::add_frame(double time, std::span<const Eigen::Vector3d> points,
                             std::span<const std::pair<int, int>> contact_pairs) {
  ++frames_;
  last_ = classify_knot(points, contact_pairs, options_.knot);
  const KnotReport& report = last_;
  if (report.type == KnotType::kTooComplex) return false;  // no information: keep what we had
  const std::vector<std::string> names = sorted_factor_names(report);
  if (names == stable_factors_ && report.type == stable_.type) {
    candidate_count_ = 0;
    return false;
  }
  if (candidate_count_ > 0 && names == candidate_factors_ && report.type == candidate_.type) {
    ++candidate_count_;
  } else {
    candidate_factors_ = names;
    candidate_ = report;
    candidate_time_ = time;
    candidate_count_ = 1;
  }
  if (candidate_count_ < std::max(1, options_.stable_frames)) return false;
  accept(candidate_time_, candidate_);
  candidate_count_ = 0;
  return true;
}

void ThrowTracker::accept(double time, const KnotReport& report) {
  const std::vector<std::string> names = sorted_factor_names(report);
  const std::vector<std::string> gained = factors_minus(names, stable_factors_);
  const std::vector<std::string> lost = factors_minus(stable_factors_, names);
  auto all_throws = [](const std::vector<std::string>& list) {
    return std::all_of(list.begin(), list.end(), [](const std::string& f) { return throw_wraps(f) > 0; });
  };
  if (lost.empty() && gained.size() == 1 && throw_wraps(gained[0]) > 0) {
    throws_.push_back({time, throw_wraps(gained[0]), throw_sense(gained[0]), false, gained[0]});
  } else if (gained.empty() && lost.size() == 1) {
    // Undo the latest throw that made this factor.
    for (auto it = throws_.rbegin(); it != throws_.rend(); ++it) {
      if (it->factor == lost[0]) {
        throws_.erase(std::next(it).base());
        break;
      }
    }
    notes_.push_back("at " + time_text(time) + " a throw came undone (" + lost[0] + ")");
  } else if (gained.size() == 1 && lost.size() == 1 && throw_wraps(gained[0]) > throw_wraps(lost[0]) &&
             throw_wraps(lost[0]) > 0 && throw_sense(gained[0]) == throw_sense(lost[0])) {
    for (auto it = throws_.rbegin(); it != throws_.rend(); ++it) {
      if (it->factor == lost[0]) {
        it->factor = gained[0];
        it->wraps = throw_wraps(gained[0]);
        break;
      }
    }
  } else {
    std::string why = "; the order of its throws is not known";
    if (!report.identified) {
      why = "; it is not in the knot table";
    } else if (!all_throws(names)) {
      why = "; it is not a sequence of throws";
    }
    notes_.push_back("at " + time_text(time) + " the knot changed to " + std::string(to_string(report.type)) + why);
    throws_.clear();
    for (const std::string& f : names) {
      if (throw_wraps(f) > 0) throws_.push_back({time, throw_wraps(f), throw_sense(f), false, f});
    }
  }
  stable_ = report;
  stable_factors_ = names;
  refresh_alternation();
}

void ThrowTracker::refresh_alternation() {
  for (std::size_t k = 0; k < throws_.size(); ++k) throws_[k].alternates = k > 0 && throws_[k].sense != throws_[k - 1].sense;
}

std::string ThrowTracker::summary() const {
  static const char* ordinals[] = {"first", "second", "third", "fourth", "fifth", "sixth"};
  static const char* wrap_words[] = {"", "single", "double", "triple"};
  if (throws_.empty()) return stable_.type == KnotType::kUnknot ? "no throw yet" : "no throws recognised: " + std::string(to_string(stable_.type));
  std::string text;
  for (std::size_t k = 0; k < throws_.size(); ++k) {
    const Throw& t = throws_[k];
    if (k > 0) text += "; ";
    text += k < 6 ? ordinals[k] : std::to_string(k + 1) + "th";
    text += " throw ";
    text += wrap_words[std::clamp(t.wraps, 1, 3)];
    if (k == 0) {
      text += " (" + std::string(to_string(t.sense)) + ")";
    } else {
      text += t.alternates ? ", alternating" : ", same hand";
    }
  }
  return text + ": " + std::string(to_string(stable_.type));
}

}  // namespace lapknot::topology
