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
  // Under the sanitizer (about 10 times slower) the violent start of two knots at hand speed runs
  // (the plain start takes the same code paths: 91 s of the sanitizer run for nothing more); the
  // Release build runs all 45.
  if (kSanitizerBuild && !(speed == 0.5 && (knot.name == "overhand" || knot.name == "square") && start == Start::Sharp)) {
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

// Violent starts left free (issue 19.6): a knot laid out as a hand-written scene lays it, with
// corners at the link scale, springs open under real nylon's bending energy with nothing holding
// its ends. Whatever the start, no link may pass through another, no step may fault, and no link
// may stretch past 1% (the spring-back is bending energy, not tension). The classifier's type is
// not asserted: an open knot's type is that of its closure along the tails, and free tails swing
// round as the knot opens (every case ends "unknot" with no link passing another). Three starts: the compact diagram smooth and with its near-right-angle
// corners (20 mm across), and the cornered one drawn 30% smaller, so that its corners span fewer
// links and spring harder.
namespace {

using FreeCase = std::tuple<int, int>;  // knot index, start (0 smooth, 1 sharp, 2 sharp and small)

std::string free_case_name(const testing::TestParamInfo<FreeCase>& info) {
  const int knot = std::get<0>(info.param), start = std::get<1>(info.param);
  std::string name = kKnots[static_cast<std::size_t>(knot)].name + "_" +
                     (start == 0 ? "smooth" : start == 1 ? "sharp" : "sharp_small");
  for (char& c : name) c = c == '-' ? '_' : c;
  return name;
}

}  // namespace

class ViolentStart : public testing::TestWithParam<FreeCase> {};

TEST_P(ViolentStart, LeftFreeItSpringsOpenKeepingItsKnot) {
  const auto& [knot_index, start] = GetParam();
  const KnotCase& knot = kKnots[static_cast<std::size_t>(knot_index)];
  if (kSanitizerBuild && !(knot.name == "overhand" && start == 2)) GTEST_SKIP() << "all of them run in the Release build";
  JamPull free;
  free.polyline = start_shape(knot, start == 0 ? Start::Smooth : Start::Sharp);
  if (start == 2) {
    for (auto& p : free.polyline) p *= 0.7;
  }
  free.free = true;
  free.max_time = 0.3;
  const JamOutcome o = knots_testing::pull_into_jam(free);
  report(knot.name + " free " + std::to_string(start), o);
  EXPECT_EQ(o.start_type, knot.name);
  EXPECT_EQ(o.pass_throughs, 0) << "first at " << o.first_pass_through_time << " s, links " << o.pass_link_a << " and "
                                << o.pass_link_b;
  EXPECT_FALSE(o.fault) << physics::to_string(o.fault_report.status) << " in " << o.fault_report.stage << " at node "
                        << o.fault_report.node << ", t = " << o.fault_time << " s";
  EXPECT_LT(o.max_strain, 0.01);
  EXPECT_GT(o.simulated, free.max_time - 2e-3);  // the run went on to the end (to the last 1 ms step)
}

INSTANTIATE_TEST_SUITE_P(FiveKnotsThreeStarts, ViolentStart, testing::Combine(testing::Range(0, 5), testing::Range(0, 3)),
                         free_case_name);
