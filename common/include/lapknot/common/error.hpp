#pragma once
// Errors for bad input at a boundary (JSON files, CLI arguments, device data, database content).
//
// Three tiers, as in the style guide: bugs are asserts; bad user input is an InputError naming the
// source (a file or "command line"), the field (a JSON path or option) and what is allowed; trouble
// inside the real-time loop is never an exception but a status and a counter.
#include <stdexcept>
#include <string>
#include <utility>

namespace lapknot {

class InputError : public std::runtime_error {
 public:
  // source: file path or "command line"; field: JSON path like "thread.diameter" or an option.
  InputError(std::string source, std::string field, const std::string& message)
      : std::runtime_error(compose(source, field, message)),
        source_(std::move(source)),
        field_(std::move(field)) {}

  const std::string& source() const { return source_; }
  const std::string& field() const { return field_; }

 private:
  static std::string compose(const std::string& source, const std::string& field, const std::string& message) {
    std::string text = source.empty() ? std::string("input") : source;
    if (!field.empty()) text += ": " + field;
    return text + ": " + message;
  }
  std::string source_;
  std::string field_;
};

}  // namespace lapknot
