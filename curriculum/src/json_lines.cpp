#include "lapknot/curriculum/json_lines.hpp"

#include <algorithm>

namespace lapknot::curriculum {

std::string child_path(const std::string& parent, std::string_view key) {
  std::string path = parent;
  if (!path.empty()) path += '.';
  path += key;
  return path;
}

std::string element_path(const std::string& parent, std::size_t index) {
  std::string path = parent;
  path += '[';
  path += std::to_string(index);
  path += ']';
  return path;
}

int line_of_offset(std::string_view text, std::size_t offset) {
  offset = std::min(offset, text.size());
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(offset), '\n'));
}

// Recursive descent over the text; each function returns false on malformed input (scan stops).
class JsonLineScanner {
 public:
  JsonLineScanner(std::string_view text, JsonLineIndex& index) : text_(text), index_(index) {}

  void run() {
    skip_space();
    index_.lines_[""] = line_;
    value("", 0);
  }

 private:
  static constexpr int kMaxDepth = 256;  // deeper files are not curricula; stop rather than recurse

  bool at_end() const { return pos_ >= text_.size(); }
  char peek() const { return text_[pos_]; }

  void skip_space() {
    while (!at_end()) {
      const char c = peek();
      if (c == '\n') ++line_;
      if (c != ' ' && c != '\t' && c != '\r' && c != '\n') break;
      ++pos_;
    }
  }

  bool string(std::string* out) {
    if (at_end() || peek() != '"') return false;
    ++pos_;
    while (!at_end()) {
      const char c = text_[pos_++];
      if (c == '"') return true;
      if (c == '\n') ++line_;
      if (c == '\\') {
        if (at_end()) return false;
        const char escaped = text_[pos_++];
        // Keys are compared after unescaping the simple escapes; \u stays verbatim (keys in our
        // schemas are ASCII, and a \u key is unknown either way).
        if (out) {
          switch (escaped) {
            case 'n': *out += '\n'; break;
            case 't': *out += '\t'; break;
            case 'r': *out += '\r'; break;
            case 'b': *out += '\b'; break;
            case 'f': *out += '\f'; break;
            case 'u': *out += "\\u"; break;
            default: *out += escaped;
          }
        }
        continue;
      }
      if (out) *out += c;
    }
    return false;
  }

  // After a member or element: a comma (more follow), the closing bracket, or malformed text.
  enum class After { more, closed, malformed };
  After after_item(char close) {
    skip_space();
    if (at_end()) return After::malformed;
    const char c = peek();
    if (c != ',' && c != close) return After::malformed;
    ++pos_;
    return c == ',' ? After::more : After::closed;
  }

  bool value(const std::string& path, int depth) {
    if (at_end() || depth > kMaxDepth) return false;
    const char c = peek();
    if (c == '{') return object(path, depth);
    if (c == '[') return array(path, depth);
    if (c == '"') return string(nullptr);
    // number or literal: consume the token's characters
    const std::size_t start = pos_;
    while (!at_end() && std::string_view("+-.0123456789eEtruefalsn").find(peek()) != std::string_view::npos) ++pos_;
    return pos_ > start;
  }

  bool object(const std::string& path, int depth) {
    ++pos_;  // '{'
    skip_space();
    if (!at_end() && peek() == '}') {
      ++pos_;
      return true;
    }
    std::map<std::string, int> seen;
    while (true) {
      skip_space();
      const int key_line = line_;
      std::string key;
      if (!string(&key)) return false;
      const std::string member = child_path(path, key);
      if (auto it = seen.find(key); it != seen.end()) {
        index_.duplicates_.push_back({member, it->second, key_line});
      } else {
        seen[key] = key_line;
        index_.lines_[member] = key_line;
      }
      skip_space();
      if (at_end() || peek() != ':') return false;
      ++pos_;
      skip_space();
      if (!value(member, depth + 1)) return false;
      const After after = after_item('}');
      if (after != After::more) return after == After::closed;
    }
  }

  bool array(const std::string& path, int depth) {
    ++pos_;  // '['
    skip_space();
    if (!at_end() && peek() == ']') {
      ++pos_;
      return true;
    }
    for (std::size_t index = 0;; ++index) {
      skip_space();
      const std::string element = element_path(path, index);
      index_.lines_.emplace(element, line_);
      if (!value(element, depth + 1)) return false;
      const After after = after_item(']');
      if (after != After::more) return after == After::closed;
    }
  }

  std::string_view text_;
  JsonLineIndex& index_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

JsonLineIndex::JsonLineIndex(std::string_view text) { JsonLineScanner(text, *this).run(); }

int JsonLineIndex::line_of(const std::string& path) const {
  std::string probe = path;
  while (true) {
    if (auto it = lines_.find(probe); it != lines_.end()) return it->second;
    if (probe.empty()) return 1;
    // Strip the last component: "a.b[2]" -> "a.b" -> "a" -> "".
    const std::size_t cut = probe.find_last_of(".[");
    probe = cut == std::string::npos ? std::string() : probe.substr(0, cut);
  }
}

}  // namespace lapknot::curriculum
