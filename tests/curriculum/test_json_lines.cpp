#include "lapknot/curriculum/json_lines.hpp"

#include <gtest/gtest.h>

namespace lapknot::curriculum {
namespace {

constexpr const char* kText = R"({
  "id": "c",
  "modules": [
    {
      "id": "m",
      "exercises": [
        { "id": "a", "note": "has \"quotes\" and , : [ ] { }" },
        {
          "id": "b"
        }
      ]
    }
  ],
  "empty": {},
  "list": [1, 2.5e3, true, null]
})";

TEST(JsonLineIndex, FindsKeysAndElements) {
  const JsonLineIndex index(kText);
  EXPECT_EQ(index.line_of(""), 1);
  EXPECT_EQ(index.line_of("id"), 2);
  EXPECT_EQ(index.line_of("modules"), 3);
  EXPECT_EQ(index.line_of("modules[0]"), 4);
  EXPECT_EQ(index.line_of("modules[0].exercises[0]"), 7);
  EXPECT_EQ(index.line_of("modules[0].exercises[0].note"), 7);
  EXPECT_EQ(index.line_of("modules[0].exercises[1]"), 8);
  EXPECT_EQ(index.line_of("modules[0].exercises[1].id"), 9);
  EXPECT_EQ(index.line_of("empty"), 14);
  EXPECT_EQ(index.line_of("list[3]"), 15);
  EXPECT_TRUE(index.duplicate_keys().empty());
}

TEST(JsonLineIndex, MissingPathsFallBackToTheirNearestAncestor) {
  const JsonLineIndex index(kText);
  EXPECT_EQ(index.line_of("modules[0].exercises[1].scene"), 8);
  EXPECT_EQ(index.line_of("modules[0].title"), 4);
  EXPECT_EQ(index.line_of("nothing.at.all"), 1);
}

TEST(JsonLineIndex, ReportsDuplicateKeys) {
  const JsonLineIndex index("{\n \"a\": 1,\n \"b\": {\"c\": 1,\n \"c\": 2},\n \"a\": 3\n}");
  ASSERT_EQ(index.duplicate_keys().size(), 2u);
  EXPECT_EQ(index.duplicate_keys()[0].path, "b.c");
  EXPECT_EQ(index.duplicate_keys()[0].first_line, 3);
  EXPECT_EQ(index.duplicate_keys()[0].line, 4);
  EXPECT_EQ(index.duplicate_keys()[1].path, "a");
  EXPECT_EQ(index.duplicate_keys()[1].line, 5);
}

TEST(JsonLineIndex, StopsQuietlyOnMalformedText) {
  const JsonLineIndex index("{\n \"a\": [1, 2,\n \"b\"");
  EXPECT_EQ(index.line_of("a"), 2);
  EXPECT_EQ(index.line_of("a[2]"), 3);
}

TEST(Paths, JoinAsDocumented) {
  EXPECT_EQ(child_path("", "modules"), "modules");
  EXPECT_EQ(child_path("modules[0]", "id"), "modules[0].id");
  EXPECT_EQ(element_path("modules", 3), "modules[3]");
  EXPECT_EQ(line_of_offset("a\nb\nc", 0), 1);
  EXPECT_EQ(line_of_offset("a\nb\nc", 2), 2);
  EXPECT_EQ(line_of_offset("a\nb\nc", 100), 3);
}

}  // namespace
}  // namespace lapknot::curriculum
