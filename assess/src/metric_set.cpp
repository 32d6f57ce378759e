#include "lapknot/assess/metric_set.hpp"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "lapknot/common/error.hpp"

namespace lapknot::assess {

void MetricSet::set(std::string name, double value, std::string unit) {
  for (Metric& m : metrics_) {
    if (m.name == name) {
      m.value = value;
      m.unit = std::move(unit);
      return;
    }
  }
  metrics_.push_back(Metric{std::move(name), value, std::move(unit)});
}

const Metric* MetricSet::find(std::string_view name) const {
  for (const Metric& m : metrics_) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

std::optional<double> MetricSet::value(std::string_view name) const {
  const Metric* m = find(name);
  if (!m) return std::nullopt;
  return m->value;
}

std::string MetricSet::to_json_text(int indent) const {
  nlohmann::json array = nlohmann::json::array();
  for (const Metric& m : metrics_) {
    nlohmann::json value = std::isfinite(m.value) ? nlohmann::json(m.value) : nlohmann::json(nullptr);
    array.push_back({{"name", m.name}, {"value", value}, {"unit", m.unit}});
  }
  return array.dump(indent);
}

MetricSet MetricSet::from_json_text(std::string_view text, const std::string& source) {
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) throw InputError(source, "", "not valid JSON (expected an array of metrics)");
  if (!doc.is_array()) throw InputError(source, "", "expected an array of {name, value, unit} objects");
  MetricSet set;
  for (std::size_t i = 0; i < doc.size(); ++i) {
    const nlohmann::json& item = doc[i];
    std::string path = "[";  // built in steps: GCC 12 gives a false -Wrestrict on "[" + s + "]"
    path += std::to_string(i);
    path += "]";
    if (!item.is_object()) throw InputError(source, path, "expected an object {name, value, unit}");
    if (!item.contains("name") || !item["name"].is_string())
      throw InputError(source, path + ".name", "required string");
    if (!item.contains("value") || !(item["value"].is_number() || item["value"].is_null()))
      throw InputError(source, path + ".value", "required number or null");
    if (item.contains("unit") && !item["unit"].is_string())
      throw InputError(source, path + ".unit", "must be a string");
    const double value = item["value"].is_null() ? std::numeric_limits<double>::quiet_NaN()
                                                 : item["value"].get<double>();
    set.set(item["name"].get<std::string>(), value, item.value("unit", std::string()));
  }
  return set;
}

}  // namespace lapknot::assess
