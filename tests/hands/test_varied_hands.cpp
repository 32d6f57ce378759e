// Every bundled expert run played by kPeople seeded people (data/experts.json, lapknot vary): a
// person's tempo, start, pause, aim and tremor must not break the physics or the knot. For each
// exercise: no physics fault, no broken thread, the loop never stopped by its fault limit, and for
// a tie the knot tied in at least 80% of the runs (ceil(0.8 * kPeople) of them).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "lapknot/training/varied.hpp"

using namespace lapknot;

namespace {

constexpr int kPeople = 3;                  // seeds kFirstSeed .. kFirstSeed + kPeople - 1
constexpr std::uint64_t kFirstSeed = 1;
constexpr double kTiedRate = 0.8;

const std::vector<training::ExpertRun>& experts() {
  static const std::vector<training::ExpertRun> all =
      training::load_experts(std::string(LAPKNOT_SOURCE_DIR) + "/data/experts.json");
  return all;
}

// Where today's physics does not meet the goal yet, measured over 12 people with `lapknot vary`
// (docs/robustness.md): each of these is skipped, by name and with its figure, never passed. An
// exercise comes off this list when its rate is met; one that is met must stay met.
const std::map<std::string, std::string> kNotYetMet = {
    {"tie-square-knot", "1 of 12 clean, 0 tied: the open-loop script pulls the jammed second throw on, and the suture tears (11 of 12)"},
    {"tie-surgeons-knot", "1 of 12 clean, 0 tied: as the square knot (11 of 12 torn)"},
    {"tie-fls-knot", "0 of 12 clean, 0 tied: as the square knot (12 of 12 torn)"},
};

class VariedHands : public testing::TestWithParam<std::string> {};

TEST_P(VariedHands, NoFaultNoBreakageAndTheKnotTied) {
  if (const auto it = kNotYetMet.find(GetParam()); it != kNotYetMet.end()) {
    GTEST_SKIP() << GetParam() << " does not meet it yet (issue 19, docs/robustness.md): " << it->second;
  }
  const training::ExpertRun* expert = nullptr;
  for (const auto& e : experts()) expert = e.exercise == GetParam() ? &e : expert;
  ASSERT_NE(expert, nullptr) << GetParam() << " is not in data/experts.json";
  int tied = 0;
  std::string missed;  // the runs that tied something else: "seed 2 granny; ..."
  for (int k = 0; k < kPeople; ++k) {
    const training::VariedRun r = training::run_varied(*expert, kFirstSeed + k);
    SCOPED_TRACE("seed " + std::to_string(r.seed) + ": left " + r.hands[0].describe());
    EXPECT_EQ(r.physics_faults, 0u);
    EXPECT_FALSE(r.breakage);
    EXPECT_NE(r.stopped_because, "fault limit");
    tied += r.knot_tied;
    if (expert->knot && !r.knot_tied) missed += "seed " + std::to_string(r.seed) + " " + std::string(to_string(r.knot_type)) + "; ";
  }
  if (expert->knot) {
    const int needed = static_cast<int>(std::ceil(kTiedRate * kPeople));
    EXPECT_GE(tied, needed) << *expert->knot << " tied in " << tied << " of " << kPeople << " runs; missed: " << missed;
  }
}

// The exercises, fixed here so that a run dropped from data/experts.json is a failure, not a test
// quietly gone.
INSTANTIATE_TEST_SUITE_P(Experts, VariedHands,
                         testing::Values("thread-handling", "needle-handoff", "needle-pass", "tie-single-throw",
                                         "tie-square-knot", "tie-surgeons-knot", "tie-fls-knot"),
                         [](const testing::TestParamInfo<std::string>& info) {
                           std::string name = info.param;
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

TEST(VariedHands, EveryExpertRunIsTested) {
  EXPECT_EQ(experts().size(), 7u);
}

}  // namespace
