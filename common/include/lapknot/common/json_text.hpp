#pragma once
// Reading JSON input files: the one place every reader (scenes, trajectories, curricula, thread
// frames) turns a file into a JSON document, so they all fail alike on what no later check can see.
//
// - A directory, a missing or unreadable file: InputError(path, "", what it is).
// - A syntax error: JsonTextError (an InputError) (source, "line L, column C", "not valid JSON: ...").
// - A number beyond the range of a double (1e999): nlohmann throws out_of_range (406), which is an
//   internal error to a caller that catches only parse_error. Here it is bad input naming the field
//   (the JSON path of the key or element being read, tracked through the parser's callback).
//
// Header-only (common has no library); whoever includes it links nlohmann_json already.
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapknot/common/error.hpp"
#include "lapknot/common/input_file.hpp"

namespace lapknot {

// What parse_json_text throws: an InputError, plus the parts a reader that collects problems (the
// curriculum's) files separately.
class JsonTextError : public InputError {
 public:
  JsonTextError(const std::string& source, const std::string& json_path, std::string detail)
      : InputError(source, json_path, detail), json_path_(json_path), detail_(std::move(detail)) {}
  JsonTextError(const std::string& source, int line, int column, std::string detail)
      : InputError(source, "line " + std::to_string(line) + ", column " + std::to_string(column), detail),
        line_(line), detail_(std::move(detail)) {}
  const std::string& json_path() const { return json_path_; }  // "" for a syntax error
  int line() const { return line_; }                            // 0 when not known
  const std::string& detail() const { return detail_; }         // the message without source and field

 private:
  std::string json_path_;
  int line_ = 0;
  std::string detail_;
};

namespace json_text_detail {

// Where the parser is: one entry per open object or array, with the key being read or the number
// of elements already read.
struct JsonPathTracker {
  struct Level {
    bool array = false;
    std::string key;
    std::size_t index = 0;
  };
  std::vector<Level> levels;

  std::string path() const {
    std::string text;
    for (const Level& level : levels) {
      // append, not operator+: GCC 12 warns falsely (-Wrestrict) on the concatenations
      if (level.array) {
        text.append("[").append(std::to_string(level.index)).append("]");
      } else if (!level.key.empty()) {
        if (!text.empty()) text.append(".");
        text.append(level.key);
      }
    }
    return text.empty() ? "(top level)" : text;
  }

  void value_done() {
    if (!levels.empty() && levels.back().array) ++levels.back().index;
  }

  bool on_event(nlohmann::json::parse_event_t event, const nlohmann::json& parsed) {
    using Event = nlohmann::json::parse_event_t;
    switch (event) {
      case Event::object_start: levels.push_back({false, "", 0}); break;
      case Event::array_start: levels.push_back({true, "", 0}); break;
      case Event::key:
        if (!levels.empty()) levels.back().key = parsed.get<std::string>();
        break;
      case Event::object_end:
      case Event::array_end:
        if (!levels.empty()) levels.pop_back();
        value_done();
        break;
      case Event::value: value_done(); break;
    }
    return true;  // keep everything
  }
};

// nlohmann's byte is one past the offending character.
inline std::pair<int, int> line_and_column(std::string_view text, std::size_t byte) {
  int line = 1, column = 1;
  for (std::size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return {line, column};
}

}  // namespace json_text_detail

inline nlohmann::json parse_json_text(std::string_view text, const std::string& source) {
  json_text_detail::JsonPathTracker tracker;
  try {
    return nlohmann::json::parse(text, [&](int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
      return tracker.on_event(event, parsed);
    });
  } catch (const nlohmann::json::parse_error& e) {
    const auto [line, column] = json_text_detail::line_and_column(text, e.byte);
    throw JsonTextError(source, line, column, std::string("not valid JSON: ") + e.what());
  } catch (const nlohmann::json::out_of_range&) {
    // The only out_of_range the parser raises: a number that no double holds (406). The callback
    // gives no position; the field is the JSON path being read.
    throw JsonTextError(source, tracker.path(),
                        "number out of range: JSON numbers here must be finite doubles (magnitude below 1.8e308)");
  }
}

// read_input_file, then parse_json_text.
inline nlohmann::json read_json_file(const std::string& path, const std::string& what = "file") {
  return parse_json_text(read_input_file(path, what), path);
}

}  // namespace lapknot
