#pragma once
// A metric set: the named numbers behind a score, in the order they were computed.
//
// Names are stable identifiers that rubrics refer to ("time", "left.path_length"); each metric's
// definition is in docs/metrics.md. A vector keeps the order for printing; sets are small (tens of
// entries), so lookup by linear search is fine.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace lapknot::assess {

struct Metric {
  std::string name;
  double value = 0.0;
  std::string unit;  // "s", "mm", "rad", "N", "N s", "count", "flag" (0/1), "ratio", "" (dimensionless)
};

class MetricSet {
 public:
  // Adds or replaces the metric with this name.
  void set(std::string name, double value, std::string unit);
  std::optional<double> value(std::string_view name) const;
  const Metric* find(std::string_view name) const;
  const std::vector<Metric>& metrics() const { return metrics_; }
  std::size_t size() const { return metrics_.size(); }

  // JSON: an array of {"name", "value", "unit"} objects. NaN and infinities are written as null
  // and read back as NaN, because JSON has no such numbers and we must not lose the entry.
  std::string to_json_text(int indent = 2) const;
  // source names the file or database row for errors (lapknot::InputError).
  static MetricSet from_json_text(std::string_view text, const std::string& source);

 private:
  std::vector<Metric> metrics_;
};

}  // namespace lapknot::assess
