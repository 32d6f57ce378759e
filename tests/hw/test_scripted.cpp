// Scripted trajectories: exact keyframes, C1 continuity, unit directions, validation messages.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/scripted.hpp>

#include <gtest/gtest.h>

#include <cmath>

namespace lapknot::hw {
namespace {

const std::string kCircle = std::string(LAPKNOT_SOURCE_DIR) + "/data/trajectories/circle.json";
const std::string kStill = std::string(LAPKNOT_SOURCE_DIR) + "/data/trajectories/still.json";

// The circle file's keyframe tips (pivot at the origin), repeated here so the test does not trust
// the parser to tell it what the parser should produce.
Eigen::Vector3d circle_tip(int k) {
  const double a = 2.0 * M_PI * k / 8.0;
  return {std::round(0.03 * std::cos(a) * 1e6) / 1e6, std::round(0.03 * std::sin(a) * 1e6) / 1e6, -0.15};
}

TEST(ScriptedTrajectory, PassesThroughEveryKeyframeExactly) {
  const ScriptedTrajectory trajectory = load_trajectory(kCircle);
  ASSERT_EQ(trajectory.keyframes().size(), 9u);
  for (int k = 0; k <= 8; ++k) {
    const DeviceSample s = trajectory.evaluate(0.25 * k);
    // 1e-12 m: the log/exp round trip of the direction costs a few ulps of a 0.15 m vector.
    EXPECT_LT((tip_position_D(s) - circle_tip(k)).norm(), 1e-12) << "keyframe " << k;
  }
  EXPECT_EQ(trajectory.evaluate(1.0).jaw_opening, 1.0);
  EXPECT_EQ(trajectory.evaluate(2.0).roll_rad, 0.5);
  EXPECT_EQ(trajectory.evaluate(0.0).roll_rad, 0.0);
}

// One-sided difference quotients at t on either side; for a C1 curve they agree to O(h * accel).
double velocity_jump(const ScriptedTrajectory& trajectory, double t, double h) {
  const Eigen::Vector3d p = tip_position_D(trajectory.evaluate(t));
  const Eigen::Vector3d left = (p - tip_position_D(trajectory.evaluate(t - h))) / h;
  const Eigen::Vector3d right = (tip_position_D(trajectory.evaluate(t + h)) - p) / h;
  return (left - right).norm();
}

TEST(ScriptedTrajectory, TipVelocityIsContinuousAcrossKeyframes) {
  const ScriptedTrajectory trajectory = load_trajectory(kCircle);
  const double h = 1e-6;
  for (int k = 1; k < 8; ++k) {
    const double t = 0.25 * k;
    // The speed is ~0.1 m/s and |a| ~ v^2/r + Hermite terms ~ 1 m/s^2, so a C1 curve gives a jump
    // of ~h*|a| = 1e-6 m/s plus rounding ~1e-16/h = 1e-10; a kink would give ~0.1 m/s.
    EXPECT_LT(velocity_jump(trajectory, t, h), 1e-4) << "at keyframe " << k;
    const Eigen::Vector3d v = (tip_position_D(trajectory.evaluate(t + h)) - tip_position_D(trajectory.evaluate(t - h))) / (2 * h);
    EXPECT_GT(v.norm(), 0.03) << "the tool really moves through keyframe " << k;
  }
}

TEST(ScriptedTrajectory, TwoKeyframesGiveTheRestToRestCubic) {
  // Zero end tangents make a two-keyframe segment the smoothstep 3s^2 - 2s^3, in closed form.
  const ScriptedTrajectory trajectory = parse_trajectory(R"({"keyframes": [
      {"t": 1, "trocar": {"pitch": 0, "yaw": 0, "depth": 0.1}, "roll": -1},
      {"t": 3, "trocar": {"pitch": 0, "yaw": 0, "depth": 0.2}, "roll": 1}]})",
                                                          "two.json");
  for (double t = 1.0; t <= 3.0; t += 0.125) {
    const double s = (t - 1.0) / 2.0, smooth = 3 * s * s - 2 * s * s * s;
    const DeviceSample sample = trajectory.evaluate(t);
    EXPECT_NEAR(sample.insertion_depth_m, 0.1 + 0.1 * smooth, 1e-15) << t;
    EXPECT_NEAR(sample.roll_rad, -1.0 + 2.0 * smooth, 1e-14) << t;
  }
}

TEST(ScriptedTrajectory, DirectionFollowsTheGreatCircleBetweenTwoKeyframes) {
  // Both keyframes lie in the x-z plane, so the log chart's line between them is a meridian:
  // the direction must stay in that plane and its angle from the axis follow the smoothstep.
  const ScriptedTrajectory trajectory = parse_trajectory(R"({"keyframes": [
      {"t": 0, "trocar": {"direction": [0, 0, -1], "depth": 0.1}},
      {"t": 1, "trocar": {"direction": [0.5, 0, -0.8660254037844386], "depth": 0.1}}]})",
                                                          "meridian.json");
  for (double t = 0.0; t <= 1.0; t += 0.1) {
    const Eigen::Vector3d d = trajectory.evaluate(t).direction_D;
    const double smooth = 3 * t * t - 2 * t * t * t;
    EXPECT_NEAR(d.y(), 0.0, 1e-15);
    EXPECT_NEAR(std::atan2(d.x(), -d.z()), M_PI / 6 * smooth, 1e-12) << t;
  }
}

TEST(ScriptedTrajectory, DirectionStaysUnitAndScalarsStayInRange) {
  const ScriptedTrajectory trajectory = load_trajectory(kCircle);
  for (double t = -0.5; t <= 2.5; t += 0.001) {
    const DeviceSample s = trajectory.evaluate(t);
    ASSERT_NEAR(s.direction_D.norm(), 1.0, 1e-14) << "t = " << t;
    ASSERT_GE(s.jaw_opening, 0.0);
    ASSERT_LE(s.jaw_opening, 1.0);
  }
}

TEST(ScriptedTrajectory, StartsAndEndsAtRest) {
  const ScriptedTrajectory trajectory = load_trajectory(kCircle);
  const double h = 1e-5;
  const Eigen::Vector3d v0 = (tip_position_D(trajectory.evaluate(h)) - tip_position_D(trajectory.evaluate(0))) / h;
  const Eigen::Vector3d v1 = (tip_position_D(trajectory.evaluate(2.0)) - tip_position_D(trajectory.evaluate(2.0 - h))) / h;
  // Zero end tangent: the quotient is ~h*|a| ~ 1e-5 m/s instead of the ~0.1 m/s mid-circle speed.
  EXPECT_LT(v0.norm(), 1e-3);
  EXPECT_LT(v1.norm(), 1e-3);
}

TEST(ScriptedTrajectory, JawDoesNotOvershootAPlateau) {
  // 0 -> 1 -> 1 -> 0: Catmull-Rom tangents would overshoot above 1 between the two 1s; the
  // monotone tangents must not (the clamp in evaluate is not what keeps it in range).
  const ScriptedTrajectory trajectory = parse_trajectory(R"({"keyframes": [
      {"t": 0, "trocar": {"pitch": 0, "yaw": 0, "depth": 0.1}, "jaw": 0},
      {"t": 0.1, "trocar": {"pitch": 0, "yaw": 0, "depth": 0.1}, "jaw": 1},
      {"t": 1.0, "trocar": {"pitch": 0, "yaw": 0, "depth": 0.1}, "jaw": 1},
      {"t": 1.1, "trocar": {"pitch": 0, "yaw": 0, "depth": 0.1}, "jaw": 0}]})",
                                                          "plateau.json");
  for (double t = 0.1; t <= 1.0; t += 0.01) EXPECT_EQ(trajectory.evaluate(t).jaw_opening, 1.0) << t;
}

TEST(ScriptedTrajectory, ButtonsAreAStepFunction) {
  const ScriptedTrajectory trajectory = load_trajectory(kCircle);
  EXPECT_EQ(trajectory.evaluate(0.999).buttons, 0u);
  EXPECT_EQ(trajectory.evaluate(1.0).buttons, 1u);
  EXPECT_EQ(trajectory.evaluate(1.999).buttons, 1u);
  EXPECT_EQ(trajectory.evaluate(2.0).buttons, 0u);
}

TEST(ScriptedDevice, HoldsTheFinalPoseAfterTheLastKeyframe) {
  ScriptedDevice device(load_trajectory(kStill));
  DeviceSample sample;
  EXPECT_EQ(device.read(0.5, sample), ReadStatus::ok);
  EXPECT_EQ(sample.jaw_opening, 0.5);  // the second keyframe inherits the first one's jaw
  EXPECT_LT((sample.direction_D - kTrocarAxis_D).norm(), 1e-15);
  EXPECT_EQ(device.read(3.0, sample), ReadStatus::end_of_stream);
  EXPECT_EQ(sample.insertion_depth_m, 0.12);
  EXPECT_EQ(sample.timestamp_s, 3.0);
}

struct BadTrajectory {
  const char* json;
  const char* field;
  const char* message;
};

class ScriptedValidation : public ::testing::TestWithParam<BadTrajectory> {};

TEST_P(ScriptedValidation, ErrorNamesFileFieldAndRange) {
  const BadTrajectory& bad = GetParam();
  try {
    parse_trajectory(bad.json, "expert.json");
    FAIL() << "accepted: " << bad.json;
  } catch (const InputError& error) {
    EXPECT_EQ(error.source(), "expert.json");
    EXPECT_EQ(error.field(), bad.field) << error.what();
    EXPECT_NE(std::string(error.what()).find(bad.message), std::string::npos) << error.what();
  }
}

#define KEY(body) R"({"keyframes": [)" body "]}"
#define AXIS R"("trocar": {"pitch": 0, "yaw": 0, "depth": 0.1})"

INSTANTIATE_TEST_SUITE_P(
    Cases, ScriptedValidation,
    ::testing::Values(
        BadTrajectory{"{not json", "line 1, column 3", "not valid JSON"},
        BadTrajectory{"[1, 2]", "(root)", "must be a JSON object"},
        BadTrajectory{KEY(R"({"t": 1e999, )" AXIS R"(})"), "keyframes[0].t", "number out of range"},  // overflows a double
        BadTrajectory{KEY(R"({"t": 0, "trocar": {"pitch": 0, "yaw": -1e400, "depth": 0.1}})"), "keyframes[0].trocar.yaw",
                      "number out of range"},
        BadTrajectory{R"({"keyframe": []})", "keyframe", "unknown key; allowed keys: description, pivot, keyframes"},
        BadTrajectory{R"({"keyframes": []})", "keyframes", "non-empty array"},
        BadTrajectory{KEY(R"({"t": 0, )" AXIS R"(, "jwa": 1})"), "keyframes[0].jwa", "unknown key"},
        BadTrajectory{KEY(R"({)" AXIS R"(})"), "keyframes[0].t", "missing"},
        BadTrajectory{KEY(R"({"t": 1, )" AXIS R"(}, {"t": 1, )" AXIS R"(})"), "keyframes[1].t", "increase strictly"},
        BadTrajectory{KEY(R"({"t": 0, )" AXIS R"(, "jaw": 1.5})"), "keyframes[0].jaw", "in [0, 1]"},
        BadTrajectory{KEY(R"({"t": "soon", )" AXIS R"(})"), "keyframes[0].t", "must be a number"},
        BadTrajectory{KEY(R"({"t": 0, "tip": [0, 0, -0.1]})"), "keyframes[0].tip", "top-level \"pivot\""},
        BadTrajectory{KEY(R"({"t": 0})"), "keyframes[0]", "exactly one of \"tip\""},
        BadTrajectory{KEY(R"({"t": 0, "trocar": {"direction": [0, 0, 0], "depth": 0.1}})"),
                      "keyframes[0].trocar.direction", "non-zero"},
        BadTrajectory{KEY(R"({"t": 0, "trocar": {"direction": [0, 0, -1], "pitch": 0, "depth": 0.1}})"),
                      "keyframes[0].trocar", "exactly one of \"direction\""},
        BadTrajectory{KEY(R"({"t": 0, "trocar": {"pitch": 2, "yaw": 0, "depth": 0.1}})"), "keyframes[0].trocar.pitch",
                      "[-1.5708, 1.5708] rad"},
        BadTrajectory{KEY(R"({"t": 0, "trocar": {"pitch": 0, "yaw": 0, "depth": 0.5}})"), "keyframes[0].trocar",
                      "outside the device's range [-0.04, 0.32] m"},
        BadTrajectory{KEY(R"({"t": 0, "trocar": {"direction": [1, 0, 0], "depth": 0.1}})"), "keyframes[0].trocar",
                      "from the trocar axis"},
        BadTrajectory{KEY(R"({"t": 0, "trocar": {"pitch": 0, "yaw": 0, "depth": 0.1, "roll": 1}})"),
                      "keyframes[0].trocar.roll", "allowed keys: direction, pitch, yaw, depth"},
        BadTrajectory{KEY(R"({"t": 0, )" AXIS R"(, "buttons": -1})"), "keyframes[0].buttons", "[0, 4294967295]"},
        BadTrajectory{R"({"pivot": [0, 0], "keyframes": [{"t": 0, )" AXIS R"(}]})", "pivot", "array of 3 numbers"},
        BadTrajectory{R"({"description": 5, "keyframes": [{"t": 0, )" AXIS R"(}]})", "description", "string"}));

TEST(ScriptedValidation, UnreadableFileIsNamed) {
  try {
    load_trajectory("/nonexistent/expert.json");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.source(), "/nonexistent/expert.json");
  }
}

}  // namespace
}  // namespace lapknot::hw
