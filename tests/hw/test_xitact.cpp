// The Xitact driver is absent from builds without the vendor SDK; xitact:N must say so clearly.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/device.hpp>
#include <lapknot/hw/xitact.hpp>

#include <gtest/gtest.h>

namespace lapknot::hw {
namespace {

TEST(Xitact, WithoutSdkTheSpecSaysHowToBuildTheDriver) {
  if (xitact_available()) GTEST_SKIP() << "this build has the Xitact SDK; the driver needs the hardware";
  try {
    make_device("xitact:1", "--right", "right");
    FAIL() << "xitact:1 was accepted without the SDK";
  } catch (const InputError& error) {
    EXPECT_EQ(error.source(), "command line");
    EXPECT_EQ(error.field(), "--right");
    const std::string message = error.what();
    EXPECT_NE(message.find("built without the Xitact SDK"), std::string::npos) << message;
    EXPECT_NE(message.find("-DLAPKNOT_WITH_XITACT=ON -DXITACT_SDK_DIR="), std::string::npos) << message;
  }
}

TEST(Xitact, ToolIndexIsValidatedBeforeTheSdkIsConsulted) {
  EXPECT_THROW(make_device("xitact:-1", "--left"), InputError);
  EXPECT_THROW(make_device("xitact:99", "--left"), InputError);
}

}  // namespace
}  // namespace lapknot::hw
