// The virtual trainee (issue 21): throw plans and skill profiles as input, and the policy's
// sessions as sessions: deterministic per seed, recorded and replayed bit for bit. The rates it
// ties at over seeds are measured in tests/ties (slow).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "input_error_of.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/training/tying.hpp"

using namespace lapknot;

namespace {
const std::string kRoot = LAPKNOT_SOURCE_DIR;
const std::string kTieScene = kRoot + "/data/scenes/instrument-tie.json";

std::string temp_file(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("lapknot-tying-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = temp_file(name);
  std::ofstream(path) << text;
  return path;
}

using test_support::error_of;
}  // namespace

TEST(ThrowPlan, KnotNamesAreTheirThrows) {
  const auto single = training::parse_throw_plan("single");
  ASSERT_EQ(single.throws.size(), 1u);
  EXPECT_EQ(single.throws[0].wraps, 1);
  EXPECT_TRUE(single.throws[0].right);
  EXPECT_EQ(to_string(single.knot), "overhand");

  const auto fls = training::parse_throw_plan("fls");
  ASSERT_EQ(fls.throws.size(), 3u);
  EXPECT_EQ(fls.throws[0].wraps, 2);
  EXPECT_TRUE(fls.throws[0].right);
  EXPECT_FALSE(fls.throws[1].right);
  EXPECT_TRUE(fls.throws[2].right);
  EXPECT_EQ(to_string(fls.knot), "fls-intracorporeal");
  EXPECT_EQ(to_string(training::parse_throw_plan("granny").knot), "granny");
  EXPECT_EQ(to_string(training::parse_throw_plan("surgeon").knot), "surgeon");
}

TEST(ThrowPlan, ThrowsNameTheKnotTheyTie) {
  EXPECT_EQ(to_string(training::parse_throw_plan("1R,1L").knot), "square");
  EXPECT_EQ(to_string(training::parse_throw_plan("1L,1R").knot), "square");
  EXPECT_EQ(to_string(training::parse_throw_plan("1R,1R").knot), "granny");
  EXPECT_EQ(to_string(training::parse_throw_plan("2R,1L").knot), "surgeon");
  EXPECT_EQ(to_string(training::parse_throw_plan("2R,1R").knot), "surgeon-granny");
  EXPECT_EQ(to_string(training::parse_throw_plan("2R,1L,1R").knot), "fls-intracorporeal");
  EXPECT_EQ(to_string(training::parse_throw_plan("2L").knot), "double-overhand");
  EXPECT_EQ(to_string(training::parse_throw_plan("1R,1L,1L").knot), "other");
}

TEST(ThrowPlan, BadPlansNameTheOptionAndWhatIsAllowed) {
  for (const std::string bad : {"", "triple", "3R", "1X", "1R,", ",1R", "1R,,1L", "1r", "1R 1L", "1R,1L,1R,1L"}) {
    const InputError e = error_of([&] { training::parse_throw_plan(bad); });
    EXPECT_EQ(e.source(), "command line") << bad;
    EXPECT_EQ(e.field(), "--tie") << bad;
    EXPECT_NE(std::string(e.what()).find("2R,1L,1R"), std::string::npos) << e.what();
  }
}

TEST(ThrowPlan, ExercisesKnotsHavePlans) {
  EXPECT_EQ(training::plan_for_knot(KnotType::kOverhand), "single");
  EXPECT_EQ(training::plan_for_knot(KnotType::kFlsIntracorporeal), "fls");
  const InputError e = error_of([] { training::plan_for_knot(KnotType::kFigureEight, "curriculum.json"); });
  EXPECT_EQ(e.field(), "required_knot");
}

TEST(SkillProfile, NamedProfilesOrderTheirSkill) {
  const auto expert = training::skill_profile("expert");
  const auto intermediate = training::skill_profile("intermediate");
  const auto novice = training::skill_profile("novice");
  EXPECT_LT(expert.tempo, intermediate.tempo);
  EXPECT_LT(intermediate.tempo, novice.tempo);
  EXPECT_LT(expert.tremor_m, novice.tremor_m);
  EXPECT_LE(expert.missed_grasp, intermediate.missed_grasp);
  EXPECT_LT(intermediate.missed_grasp, novice.missed_grasp);
  EXPECT_EQ(expert.tear, 0.0);
  EXPECT_GT(novice.tear, 0.0);
}

TEST(SkillProfile, JsonFileOverridesItsBase) {
  const std::string path = write_file("slow.json", R"({"name": "slow novice", "base": "novice", "tempo": 2.5, "tremor_mm": 0.5,
    "tremor_hz": [6, 9], "wrong_sense": 1})");
  const auto s = training::skill_profile(path);
  EXPECT_EQ(s.name, "slow novice");
  EXPECT_DOUBLE_EQ(s.tempo, 2.5);
  EXPECT_DOUBLE_EQ(s.tremor_m, 0.5e-3);
  EXPECT_DOUBLE_EQ(s.tremor_hz_min, 6);
  EXPECT_DOUBLE_EQ(s.tremor_hz_max, 9);
  EXPECT_DOUBLE_EQ(s.wrong_sense, 1.0);
  EXPECT_DOUBLE_EQ(s.missed_grasp, training::skill_profile("novice").missed_grasp);  // from the base
}

TEST(SkillProfile, BadContentNamesTheFileTheFieldAndTheRange) {
  struct Case {
    const char* text;
    const char* field;
  };
  for (const Case c : {Case{R"({"tempo": 9})", "tempo"}, Case{R"({"tear": -0.1})", "tear"},
                       Case{R"({"tremor_hz": [12, 6]})", "tremor_hz[1]"}, Case{R"({"speed": 1})", "speed"},
                       Case{R"({"base": "master"})", "base"}, Case{R"({"missed_grasp": "often"})", "missed_grasp"}}) {
    const std::string path = write_file("bad.json", c.text);
    const InputError e = error_of([&] { training::skill_profile(path); });
    EXPECT_EQ(e.source(), path) << c.text;
    EXPECT_NE(e.field().find(c.field), std::string::npos) << c.text << ": " << e.what();
  }
  const InputError e = error_of([] { training::skill_profile("master"); });
  EXPECT_EQ(e.field(), "--skill");
}

TEST(TyingPolicy, RefusesASceneWithoutInstruments) {
  const engine::Scene scene = engine::load_scene(kRoot + "/data/scenes/hanging-thread.json");
  const InputError e = error_of([&] { training::TyingPolicy(scene, training::parse_throw_plan("single"), {}, 1); });
  EXPECT_EQ(e.field(), "environment.instruments");
}

// The start of a tie (the long end taken, the wrap begun) is enough to tell seeds apart and to
// check determinism and replay; whole ties are in tests/ties.
namespace {
training::TieResult tie_start(std::uint64_t seed, const std::string& record = "", const std::string& skill = "novice") {
  training::SessionSpec spec;
  spec.max_duration = 1.0;
  spec.record_path = record;
  return training::run_tie(kTieScene, training::parse_throw_plan("single"), training::skill_profile(skill), seed, spec);
}
}  // namespace

TEST(TyingPolicy, SameSeedSameBitsOtherSeedOtherHand) {
  const auto a = tie_start(7), b = tie_start(7), c = tie_start(8);
  EXPECT_EQ(a.session.state_hash, b.session.state_hash);
  EXPECT_NE(a.session.state_hash, c.session.state_hash);
  ASSERT_FALSE(a.session.trace.instruments[1].time.empty());
  EXPECT_EQ(a.log.phases, b.log.phases);
}

TEST(TyingPolicy, ItsRecordingReplaysBitForBit) {
  const std::string path = temp_file("policy.lkrec");
  const auto run = tie_start(3, path);
  const training::RecordingInfo info = training::recording_info(path);
  EXPECT_TRUE(info.coupled_instruments);  // the policy drives the coupled instrument model
  const training::SessionResult replayed = training::run_session(training::replay_spec(path));
  EXPECT_EQ(replayed.state_hash, run.session.state_hash);
  ASSERT_TRUE(info.final_state_hash.has_value());
  EXPECT_EQ(*info.final_state_hash, run.session.state_hash);
}

TEST(TyingPolicy, HoldsTheLongEndAndWrapsInThePlannedSense) {
  // A second into the plan the right has taken the long end's node 3 and begun its orbit.
  const auto run = tie_start(1, "", "expert");
  bool grasped = false;
  for (const auto& e : run.session.events) grasped = grasped || (e.kind == hw::EventKind::grasp && e.instrument == 1 && e.code == 3);
  EXPECT_TRUE(grasped);
  ASSERT_GE(run.log.phases.size(), 2u);
  EXPECT_NE(run.log.phases[1].find("wrap"), std::string::npos) << run.log.phases[1];
}
