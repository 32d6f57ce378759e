// Knots pulled into their jam (issue 30): five knots, three starts, three pull speeds, each pulled
// by its ends into its jam and on to 20 N of end tension (jam_pull.hpp). Every frame must keep the
// start's knot type, no two links may pass through each other at any accepted physics sub-step,
// and no step may fault. One ctest test per case, so each pull runs once per process and the
// matrix spreads over the cores; LAPKNOT_JAM_REPORT=1 prints each case's figures.
#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "knot_cases.hpp"

using namespace lapknot;
using namespace lapknot::knots_testing;

namespace {

using MatrixCase = std::tuple<int, Start, double>;  // knot index, start, relative pull speed (m/s)

std::string case_name(const testing::TestParamInfo<MatrixCase>& info) {
  const auto& [knot, start, speed] = info.param;
  std::string name = kKnots[static_cast<std::size_t>(knot)].name + "_" + name_of(start) + "_" +
                     std::to_string(static_cast<int>(speed * 1000 + 0.5)) + "mm_per_s";
  for (char& c : name) {
    if (c == '-') c = '_';
  }
  return name;
}

}  // namespace

class JamMatrix : public testing::TestWithParam<MatrixCase> {};

TEST_P(JamMatrix, KeepsItsKnotThroughTheJamToTwentyNewtons) {
  const auto& [knot_index, start, speed] = GetParam();
  const KnotCase& knot = kKnots[static_cast<std::size_t>(knot_index)];
  // Under the sanitizer (about 10 times slower) the violent and the plain start at hand speed run;
  // the Release build runs all 45.
  if (kSanitizerBuild && !(speed == 0.5 && (knot.name == "overhand" || knot.name == "square") && start != Start::Loose)) {
    GTEST_SKIP() << "the whole matrix runs in the Release build";
  }
  JamPull pull;
  pull.polyline = start_shape(knot, start);
  pull.speed = speed;
  const JamOutcome outcome = knots_testing::pull_into_jam(pull);
  report(knot.name + " " + name_of(start) + " " + std::to_string(speed), outcome);
  expect_kept(outcome, knot.name);
}

INSTANTIATE_TEST_SUITE_P(FiveKnotsThreeStartsThreeSpeeds, JamMatrix,
                         testing::Combine(testing::Range(0, 5), testing::Values(Start::Smooth, Start::Sharp, Start::Loose),
                                          testing::Values(0.5, 0.2, 0.05)),
                         case_name);
