#pragma once
// Line numbers for JSON paths, so a validation message can say "line 42".
//
// nlohmann::json keeps no source positions (its SAX events carry none), so we scan the text once
// more with a small tokenizer of our own that records, for every value, its path and the line of
// its key (object members) or of its first character (array elements). The scan also finds
// duplicate keys, which nlohmann's parser silently collapses to the last one. It is not a
// validating parser: on malformed text it stops, and nlohmann's parse error is reported instead.
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace lapknot::curriculum {

class JsonLineIndex {
 public:
  explicit JsonLineIndex(std::string_view text);

  // Line (1-based) of `path`, or of its nearest recorded ancestor (a missing key is reported at
  // the object that lacks it). Paths look like "modules[0].exercises[2].rubric.cutoff_s"; the
  // root is "".
  int line_of(const std::string& path) const;

  struct DuplicateKey {
    std::string path;  // path of the repeated key
    int first_line = 0;
    int line = 0;
  };
  const std::vector<DuplicateKey>& duplicate_keys() const { return duplicates_; }

 private:
  std::map<std::string, int> lines_;
  std::vector<DuplicateKey> duplicates_;
  friend class JsonLineScanner;
};

// Line (1-based) of a byte offset in `text` (for parser errors).
int line_of_offset(std::string_view text, std::size_t offset);

// Appends a member or element to a path: child_path("a", "b") = "a.b", child_path("", "b") = "b",
// element_path("a", 2) = "a[2]".
std::string child_path(const std::string& parent, std::string_view key);
std::string element_path(const std::string& parent, std::size_t index);

}  // namespace lapknot::curriculum
