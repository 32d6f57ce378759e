// LAPKNOT_ASSERT switched off (as under NDEBUG in Release): no abort, the condition is not evaluated.
#undef LAPKNOT_ENABLE_ASSERTS
#define LAPKNOT_ENABLE_ASSERTS 0
#include <lapknot/common/error.hpp>

#include <gtest/gtest.h>

namespace lapknot {
namespace {

TEST(AssertOff, NeitherAbortsNorEvaluatesTheCondition) {
  int evaluated = 0;
  auto fails = [&] {
    ++evaluated;
    return false;
  };
  LAPKNOT_ASSERT(fails(), "compiled out");
  EXPECT_EQ(evaluated, 0);
}

TEST(AssertOff, LeavesDemandOn) { EXPECT_THROW(LAPKNOT_DEMAND(false, "still checked"), BugError); }

}  // namespace
}  // namespace lapknot
