// Frame helpers and the device factory.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/device.hpp>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <random>

namespace lapknot::hw {
namespace {

const std::string kSourceDir = LAPKNOT_SOURCE_DIR;

TEST(DeviceFrames, ToolRotationIsARotationTakingTheAxisToTheDirection) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-1.2, 1.2), roll(-3.0, 3.0);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d d = direction_from_pitch_yaw(angle(rng) * 0.7, angle(rng) * 0.7);
    const double r = roll(rng);
    const Eigen::Matrix3d R = tool_rotation_D(d, r);
    // 1e-12: a handful of double roundings on unit-size entries.
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    EXPECT_LT((R * kTrocarAxis_D - d).norm(), 1e-12);
    EXPECT_NEAR(roll_from_rotation_D(R), r, 1e-9);
  }
}

TEST(DeviceFrames, PitchYawConventionTiltsTowardsYAndX) {
  EXPECT_LT((direction_from_pitch_yaw(0, 0) - kTrocarAxis_D).norm(), 1e-15);
  const Eigen::Vector3d pitched = direction_from_pitch_yaw(0.3, 0.0);
  EXPECT_NEAR(pitched.y(), std::sin(0.3), 1e-15);
  EXPECT_NEAR(pitched.x(), 0.0, 1e-15);
  const Eigen::Vector3d yawed = direction_from_pitch_yaw(0.0, 0.3);
  EXPECT_NEAR(yawed.x(), std::sin(0.3), 1e-15);
  EXPECT_NEAR(direction_from_pitch_yaw(0.4, -0.9).norm(), 1.0, 1e-15);
}

TEST(DeviceFrames, TipIsPivotPlusDepthAlongDirection) {
  DeviceSample s;
  s.direction_D = Eigen::Vector3d(0.6, 0.0, -0.8);
  s.insertion_depth_m = 0.1;
  const Eigen::Vector3d tip = tip_position(s, Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR(tip.x(), 1.06, 1e-15);
  EXPECT_NEAR(tip.y(), 2.0, 1e-15);
  EXPECT_NEAR(tip.z(), 2.92, 1e-15);
}

void expect_spec_error(const std::string& spec, const std::string& needle) {
  try {
    make_device(spec, "--left", "left");
    FAIL() << spec << " was accepted";
  } catch (const InputError& error) {
    EXPECT_EQ(error.source(), "command line") << spec;
    EXPECT_EQ(error.field(), "--left") << spec;
    EXPECT_NE(std::string(error.what()).find(needle), std::string::npos) << error.what();
  }
}

TEST(MakeDevice, BadSpecsNameTheOptionAndWhatIsAllowed) {
  expect_spec_error("nonsense", "expected scripted:PATH");
  expect_spec_error("haptic:3", "unknown device kind 'haptic'");
  expect_spec_error("scripted:", "missing its argument");
  expect_spec_error("igtl:localhost", "needs HOST:PORT");
  expect_spec_error("igtl:localhost:99999", "[1, 65535]");
  expect_spec_error("igtl:localhost:12ab", "igtl port");
  expect_spec_error("xitact:left", "xitact tool index");
}

TEST(MakeDevice, ScriptedFileErrorsNameTheFile) {
  const std::string path = kSourceDir + "/data/trajectories/does-not-exist.json";
  try {
    make_device("scripted:" + path, "--left");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.source(), path);
  }
}

TEST(MakeDevice, BuildsAScriptedDevice) {
  auto device = make_device("scripted:" + kSourceDir + "/data/trajectories/still.json", "--left");
  EXPECT_EQ(device->kind(), "scripted");
  device->open();
  DeviceSample sample;
  EXPECT_EQ(device->read(0.5, sample), ReadStatus::ok);
  EXPECT_NEAR(sample.insertion_depth_m, 0.12, 1e-15);
  device->close();
}

TEST(MakeDevice, IgtlSpecIsParsedWithoutConnecting) {
  auto device = make_device("igtl:127.0.0.1:18944#Tool", "--right");
  EXPECT_EQ(device->kind(), "igtl");
  DeviceSample sample;
  EXPECT_EQ(device->read(0.0, sample), ReadStatus::disconnected);  // never opened
}

// A tracker takes no force (limits 0 N); "?force=N" is a bridge to a haptic device.
TEST(MakeDevice, IgtlForceOptionSetsTheForceLimits) {
  EXPECT_EQ(make_device("igtl:127.0.0.1:18944#Tool", "--right")->limits().max_force_norm_N, 0.0);
  for (const char* spec : {"igtl:127.0.0.1:18944?force=12.5#Tool", "igtl-listen:18944?force=12.5"}) {
    const DeviceLimits limits = make_device(spec, "--right")->limits();
    EXPECT_EQ(limits.max_force_norm_N, 12.5) << spec;
    EXPECT_EQ(limits.max_force_per_axis_N, 12.5) << spec;
    EXPECT_EQ(limits.max_roll_torque_Nm, 0.0) << spec;
  }
  for (const char* spec : {"igtl:127.0.0.1:18944?force=40", "igtl:127.0.0.1:18944?force=0", "igtl:127.0.0.1:18944?torque=1",
                           "igtl:127.0.0.1:18944?force=3N"}) {
    try {
      make_device(spec, "--right");
      ADD_FAILURE() << spec << " was accepted";
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find("?force=N"), std::string::npos) << error.what();
    }
  }
}

TEST(MakeDevice, IgtlListenSpecIsParsedWithoutListening) {
  for (const char* spec : {"igtl-listen:18944#Left", "igtl-listen:127.0.0.1:18944"}) {
    auto device = make_device(spec, "--left");
    EXPECT_EQ(device->kind(), "igtl");
    DeviceSample sample;
    EXPECT_EQ(device->read(0.0, sample), ReadStatus::disconnected);  // never opened
  }
  try {
    make_device("igtl-listen:port", "--left");
    FAIL() << "a port that is not a number";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("igtl port"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace lapknot::hw
