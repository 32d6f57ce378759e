#include "lapknot/assess/rubric.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace lapknot::assess {
namespace {

TEST(CompareOp, SpellingsRoundTrip) {
  for (const char* text : {"<=", "<", ">=", ">", "=="}) {
    CompareOp op;
    ASSERT_TRUE(parse_compare_op(text, op)) << text;
    EXPECT_STREQ(to_string(op), text);
  }
  CompareOp op;
  EXPECT_FALSE(parse_compare_op("=<", op));
  EXPECT_FALSE(parse_compare_op("", op));
}

TEST(CompareOp, EdgesAtTheThreshold) {
  EXPECT_TRUE(compare(112.0, CompareOp::less_equal, 112.0));
  EXPECT_FALSE(compare(112.0, CompareOp::less, 112.0));
  EXPECT_TRUE(compare(112.0, CompareOp::greater_equal, 112.0));
  EXPECT_FALSE(compare(112.0, CompareOp::greater, 112.0));
  EXPECT_TRUE(compare(1.0, CompareOp::equal, 1.0));
  EXPECT_FALSE(compare(std::nextafter(1.0, 2.0), CompareOp::equal, 1.0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (CompareOp op : {CompareOp::less_equal, CompareOp::less, CompareOp::greater_equal, CompareOp::greater,
                       CompareOp::equal})
    EXPECT_FALSE(compare(nan, op, 0.0));
}

}  // namespace
}  // namespace lapknot::assess
