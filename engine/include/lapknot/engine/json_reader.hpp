#pragma once
// Strict reading of JSON input files: every value is read through a Reader that knows its JSON
// path, so an error names the file, the field and the allowed range; unknown keys are refused.
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "lapknot/common/error.hpp"

namespace lapknot::engine {

class Reader {
 public:
  Reader(const nlohmann::json& value, std::string source, std::string path = "")
      : value_(value), source_(std::move(source)), path_(std::move(path)) {}

  // Parses a file (lapknot/common/json_text.hpp): a syntax error names the file, line and column;
  // a number out of the double range names the field.
  static nlohmann::json parse_file(const std::string& path);

  const nlohmann::json& value() const { return value_; }
  const std::string& path() const { return path_; }
  const std::string& source() const { return source_; }
  bool has(const std::string& key) const { return value_.is_object() && value_.contains(key); }
  Reader at(const std::string& key) const;      // required key
  Reader at(std::size_t index) const;           // array element
  std::size_t size() const;                      // array length (requires an array)

  [[noreturn]] void fail(const std::string& message) const { throw InputError(source_, path_.empty() ? "(top level)" : path_, message); }

  void expect_object(const std::vector<std::string>& allowed_keys) const;
  void expect_array() const;
  double number() const;
  double number_in(double lo, double hi, bool lo_open = false, bool hi_open = false) const;
  int integer_in(int lo, int hi) const;
  bool boolean() const;
  std::string string() const;
  std::string one_of(const std::vector<std::string>& choices) const;
  Eigen::Vector3d vector3() const;  // [x, y, z], finite

  // Optional-key helpers: the default when absent.
  double number_or(const std::string& key, double fallback, double lo, double hi, bool lo_open = false) const;
  bool boolean_or(const std::string& key, bool fallback) const;

 private:
  const nlohmann::json& value_;
  std::string source_;
  std::string path_;
};

}  // namespace lapknot::engine
