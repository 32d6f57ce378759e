#include "lapknot/assess/accuracy.hpp"

#include <gtest/gtest.h>

namespace lapknot::assess {
namespace {

TEST(PunctureErrors, EachPunctureMeasuresToItsNearestMark) {
  const std::vector<Vec3> marks = {{0.0, 0.0, 0.0}, {0.02, 0.0, 0.0}};
  // Entry 0.5 mm off the first mark, exit 3-4-5 mm (5 mm) off the second; listed in reverse order.
  const std::vector<Vec3> punctures = {{0.023, 0.004, 0.0}, {0.0, 0.0, 0.0005}};
  const std::vector<double> errors = puncture_errors(punctures, marks);
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_NEAR(errors[0], 0.005, 1e-12);
  EXPECT_NEAR(errors[1], 0.0005, 1e-12);
}

TEST(PunctureErrors, NoMarksMeansNothingToMeasure) {
  const std::vector<Vec3> punctures = {{0.0, 0.0, 0.0}};
  EXPECT_TRUE(puncture_errors(punctures, {}).empty());
}

}  // namespace
}  // namespace lapknot::assess
