#pragma once
// The Xitact IHP driver. It is compiled only when CMake finds the vendor SDK
// (-DLAPKNOT_WITH_XITACT=ON -DXITACT_SDK_DIR=...); otherwise make_xitact_device throws a clear
// InputError, so nothing else in lapknot depends on the SDK. See docs/devices.md.
#include <lapknot/hw/device.hpp>

#include <memory>
#include <string>

namespace lapknot::hw {

// True in builds that contain the driver.
bool xitact_available();

// Tool tool_index of the IHP (0 or 1 on a two-tool device). field names the option for errors.
std::unique_ptr<InstrumentDevice> make_xitact_device(int tool_index, const std::string& field = "device");

}  // namespace lapknot::hw
