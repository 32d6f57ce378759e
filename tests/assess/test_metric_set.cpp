#include "lapknot/assess/metric_set.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "lapknot/common/error.hpp"

namespace lapknot::assess {
namespace {

TEST(MetricSet, SetReplacesByNameAndKeepsOrder) {
  MetricSet set;
  set.set("time", 10.0, "s");
  set.set("left.path_length", 200.0, "mm");
  set.set("time", 12.0, "s");
  ASSERT_EQ(set.size(), 2u);
  EXPECT_EQ(set.metrics()[0].name, "time");
  EXPECT_EQ(*set.value("time"), 12.0);
  EXPECT_FALSE(set.value("missing").has_value());
}

TEST(MetricSet, JsonRoundTripKeepsNaNAsNull) {
  MetricSet set;
  set.set("time", 112.25, "s");
  set.set("left.sparc", std::numeric_limits<double>::quiet_NaN(), "");
  const std::string text = set.to_json_text();
  EXPECT_NE(text.find("null"), std::string::npos);
  const MetricSet back = MetricSet::from_json_text(text, "test");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(*back.value("time"), 112.25);
  EXPECT_EQ(back.find("time")->unit, "s");
  EXPECT_TRUE(std::isnan(*back.value("left.sparc")));
}

TEST(MetricSet, BadJsonNamesTheField) {
  try {
    MetricSet::from_json_text(R"([{"name": "time", "value": 1}, {"name": 3, "value": 1}])", "row 7");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "row 7");
    EXPECT_EQ(e.field(), "[1].name");
  }
  EXPECT_THROW(MetricSet::from_json_text("{", "x"), InputError);
  EXPECT_THROW(MetricSet::from_json_text(R"({"time": 1})", "x"), InputError);
  EXPECT_THROW(MetricSet::from_json_text(R"([{"name": "t", "value": "1"}])", "x"), InputError);
}

}  // namespace
}  // namespace lapknot::assess
