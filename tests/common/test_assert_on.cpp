// LAPKNOT_ASSERT switched on (as in a debug build), whatever NDEBUG says: it aborts with the report.
#undef LAPKNOT_ENABLE_ASSERTS
#define LAPKNOT_ENABLE_ASSERTS 1
#include <lapknot/common/error.hpp>

#include <gtest/gtest.h>

namespace lapknot {
namespace {

int halve(int even) {
  LAPKNOT_ASSERT(even % 2 == 0, "halve wants an even number");
  return even / 2;
}

TEST(AssertOnDeathTest, PassesWhenTheConditionHolds) { EXPECT_EQ(halve(6), 3); }

TEST(AssertOnDeathTest, AbortsWithFileLineConditionAndMessage) {
  EXPECT_DEATH(halve(7), "lapknot: bug: .*test_assert_on.cpp:[0-9]+: halve wants an even number \\(failed: even % 2 == 0\\)");
}

}  // namespace
}  // namespace lapknot
