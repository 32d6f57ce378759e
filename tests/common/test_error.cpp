// The "this is a bug" tier: LAPKNOT_DEMAND always throws BugError; LAPKNOT_ASSERT does what this
// build's NDEBUG says (test_assert_on.cpp and test_assert_off.cpp pin both ways in every build).
#include <gtest/gtest.h>

#include <lapknot/common/error.hpp>

#include <string>

namespace lapknot {
namespace {

int checked_index(int index, int size) {
  LAPKNOT_DEMAND(index >= 0 && index < size, "index out of range");
  return index;
}

TEST(Demand, PassesThroughWhenTheConditionHolds) { EXPECT_EQ(checked_index(2, 3), 2); }

TEST(Demand, ThrowsABugErrorNamingFileLineConditionAndMessage) {
  const int line = __LINE__ + 2;
  try {
    LAPKNOT_DEMAND(1 + 1 == 3, "arithmetic is broken");
    FAIL() << "no throw";
  } catch (const BugError& e) {
    EXPECT_EQ(e.line(), line);
    EXPECT_NE(std::string(e.file()).find("test_error.cpp"), std::string::npos) << e.file();
    EXPECT_STREQ(e.condition(), "1 + 1 == 3");
    const std::string what = e.what();
    EXPECT_NE(what.find("test_error.cpp:" + std::to_string(line) + ": arithmetic is broken"), std::string::npos) << what;
    EXPECT_NE(what.find("(failed: 1 + 1 == 3)"), std::string::npos) << what;
  }
}

TEST(Demand, IsALogicErrorAndNeverAnInputError) {
  EXPECT_THROW(checked_index(3, 3), std::logic_error);
  bool taken_for_input = false;
  try {
    checked_index(-1, 3);
  } catch (const InputError&) {
    taken_for_input = true;
  } catch (const BugError&) {
  }
  EXPECT_FALSE(taken_for_input);
}

TEST(Demand, BuildsTheMessageOnlyWhenItFails) {
  int built = 0;
  auto message = [&] {
    ++built;
    return std::string("never needed");
  };
  LAPKNOT_DEMAND(true, message());
  EXPECT_EQ(built, 0);
  EXPECT_THROW(LAPKNOT_DEMAND(false, message()), BugError);
  EXPECT_EQ(built, 1);
}

TEST(Demand, IsOneStatementInAnIfWithoutBraces) {
  int count = 0;
  if (count == 0)
    LAPKNOT_DEMAND(count == 0, "not reached");
  else
    ++count;
  EXPECT_EQ(count, 0);
}

// What LAPKNOT_ASSERT does in this build: Release (NDEBUG) compiles it out, a debug build aborts.
TEST(AssertDeathTest, FollowsThisBuildsNdebug) {
  int evaluated = 0;
  auto fails = [&] {
    ++evaluated;
    return false;
  };
#ifdef NDEBUG
  EXPECT_EQ(LAPKNOT_ENABLE_ASSERTS, 0);
  LAPKNOT_ASSERT(fails(), "compiled out");
  EXPECT_EQ(evaluated, 0) << "a Release assert must not evaluate its condition";
#else
  EXPECT_EQ(LAPKNOT_ENABLE_ASSERTS, 1);
  EXPECT_DEATH(LAPKNOT_ASSERT(fails(), "debug build"), "lapknot: bug: .*test_error.cpp:[0-9]+: debug build \\(failed: fails\\(\\)\\)");
#endif
}

}  // namespace
}  // namespace lapknot
