#include "lapknot/common/content_hash.hpp"

#include <gtest/gtest.h>

namespace lapknot::curriculum {
namespace {

// Published FNV-1a 64 test vectors (Fowler/Noll/Vo reference list).
TEST(Fnv1a64, MatchesPublishedVectors) {
  EXPECT_EQ(fnv1a64(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ull);
}

TEST(ContentHash, NamesTheAlgorithmAndChangesWithOneByte) {
  EXPECT_EQ(content_hash("foobar"), "fnv1a64:85944171f73967e8");
  EXPECT_NE(content_hash("{\"a\": 1}"), content_hash("{\"a\": 2}"));
  EXPECT_EQ(content_hash("").size(), 8u + 16u);
}

}  // namespace
}  // namespace lapknot::curriculum
