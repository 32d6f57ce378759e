#include "lapknot/engine/json_reader.hpp"

#include <cmath>
#include <sstream>

#include "lapknot/common/json_text.hpp"

namespace lapknot::engine {

namespace {
std::string type_name(const nlohmann::json& v) { return v.type_name(); }
std::string format(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}
}  // namespace

nlohmann::json Reader::parse_file(const std::string& path) { return read_json_file(path); }

Reader Reader::at(const std::string& key) const {
  if (!value_.is_object()) fail("must be an object, not " + type_name(value_));
  const auto it = value_.find(key);
  const std::string child = path_.empty() ? key : path_ + "." + key;
  if (it == value_.end()) throw InputError(source_, child, "is required");
  return Reader(*it, source_, child);
}

Reader Reader::at(std::size_t index) const {
  expect_array();
  if (index >= value_.size()) fail("has no element " + std::to_string(index));
  return Reader(value_[index], source_, path_ + "[" + std::to_string(index) + "]");
}

std::size_t Reader::size() const {
  expect_array();
  return value_.size();
}

void Reader::expect_object(const std::vector<std::string>& allowed) const {
  if (!value_.is_object()) fail("must be an object, not " + type_name(value_));
  for (const auto& item : value_.items()) {
    bool known = false;
    for (const auto& k : allowed) known = known || k == item.key();
    if (!known) {
      std::string list;
      for (const auto& k : allowed) list += (list.empty() ? "" : ", ") + k;
      throw InputError(source_, path_.empty() ? item.key() : path_ + "." + item.key(),
                       "unknown field (allowed: " + list + ")");
    }
  }
}

void Reader::expect_array() const {
  if (!value_.is_array()) fail("must be an array, not " + type_name(value_));
}

double Reader::number() const {
  if (!value_.is_number()) fail("must be a number, not " + type_name(value_));
  const double v = value_.get<double>();
  if (!std::isfinite(v)) fail("must be finite");
  return v;
}

double Reader::number_in(double lo, double hi, bool lo_open, bool hi_open) const {
  const double v = number();
  const bool below = lo_open ? v <= lo : v < lo;
  const bool above = hi_open ? v >= hi : v > hi;
  if (below || above) {
    fail("is " + format(v) + ", allowed " + (lo_open ? "(" : "[") + format(lo) + ", " + format(hi) + (hi_open ? ")" : "]"));
  }
  return v;
}

int Reader::integer_in(int lo, int hi) const {
  if (!value_.is_number_integer()) fail("must be an integer, not " + type_name(value_));
  const auto v = value_.get<long long>();
  if (v < lo || v > hi) fail("is " + std::to_string(v) + ", allowed " + std::to_string(lo) + " to " + std::to_string(hi));
  return static_cast<int>(v);
}

bool Reader::boolean() const {
  if (!value_.is_boolean()) fail("must be true or false, not " + type_name(value_));
  return value_.get<bool>();
}

std::string Reader::string() const {
  if (!value_.is_string()) fail("must be a string, not " + type_name(value_));
  return value_.get<std::string>();
}

std::string Reader::one_of(const std::vector<std::string>& choices) const {
  const std::string v = string();
  std::string list;
  for (const auto& c : choices) {
    if (c == v) return v;
    list += (list.empty() ? "" : ", ") + c;
  }
  fail("is \"" + v + "\", allowed: " + list);
}

Eigen::Vector3d Reader::vector3() const {
  if (!value_.is_array() || value_.size() != 3) fail("must be an array of 3 numbers [x, y, z]");
  return {at(0).number(), at(1).number(), at(2).number()};
}

double Reader::number_or(const std::string& key, double fallback, double lo, double hi, bool lo_open) const {
  return has(key) ? at(key).number_in(lo, hi, lo_open) : fallback;
}

bool Reader::boolean_or(const std::string& key, bool fallback) const { return has(key) ? at(key).boolean() : fallback; }

}  // namespace lapknot::engine
