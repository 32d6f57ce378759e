// Xitact IHP driver, built only against the vendor SDK (LAPKNOT_HAVE_XITACT_SDK).
//
// UNTESTED: the SDK is not public and was not available when this was written. The calls and
// structures follow how public simulator drivers use the SDK: xiTrocarAcquire/Release around a
// session, xiTrocarQueryStates then xiTrocarGetState(tool, &XiToolState) per read (fields
// trocarDir[3], toolDepth, toolRoll, opening, flags with XI_ToolButtonMain/Left/Right), and
// xiTrocarSetForce(tool, &XiToolForce{tipForce[3], rollForce}) then xiTrocarFlushForces per
// write. The SDK's trocar frame is taken to be D (device.hpp); if the first run on hardware shows
// other axes, the fix is the one matrix R_D_X below.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/xitact.hpp>

#if defined(LAPKNOT_HAVE_XITACT_SDK)
#include LAPKNOT_XITACT_HEADER
#include <Eigen/Core>
#include <mutex>
#endif

namespace lapknot::hw {

#if defined(LAPKNOT_HAVE_XITACT_SDK)

namespace {

// The SDK is process-global: acquire it once for all tools, release it with the last one.
std::mutex sdk_mutex;
int sdk_users = 0;

// Rotation from the SDK's trocar axes to D; identity until checked on hardware.
const Eigen::Matrix3d R_D_X = Eigen::Matrix3d::Identity();

class XitactDevice final : public InstrumentDevice {
 public:
  explicit XitactDevice(int tool_index) : tool_index_(tool_index) {}
  ~XitactDevice() override { close(); }

  void open() override {
    if (open_) return;
    std::lock_guard lock(sdk_mutex);
    if (sdk_users++ == 0) xiTrocarAcquire();
    open_ = true;
  }

  ReadStatus read(double t_now_s, DeviceSample& sample) override {
    if (!open_) return ReadStatus::disconnected;
    XiToolState state;
    xiTrocarQueryStates();
    xiTrocarGetState(tool_index_, &state);
    const Eigen::Vector3d direction_X(state.trocarDir[0], state.trocarDir[1], state.trocarDir[2]);
    sample.timestamp_s = t_now_s;
    sample.direction_D = R_D_X * direction_X;
    sample.insertion_depth_m = state.toolDepth;
    sample.roll_rad = state.toolRoll;
    sample.jaw_opening = state.opening;
    sample.buttons = ((state.flags & XI_ToolButtonMain) ? 1u : 0u) | ((state.flags & XI_ToolButtonLeft) ? 2u : 0u) |
                     ((state.flags & XI_ToolButtonRight) ? 4u : 0u);
    return ReadStatus::ok;  // the guard checks plausibility; the SDK reports no errors per read
  }

  void write(const ForceCommand& command) override {
    if (!open_) return;
    const Eigen::Vector3d force_X = R_D_X.transpose() * command.tip_force_D;
    XiToolForce force{};
    for (int k = 0; k < 3; ++k) force.tipForce[k] = static_cast<float>(force_X[k]);
    force.rollForce = static_cast<float>(command.roll_torque_Nm);
    xiTrocarSetForce(tool_index_, &force);
    xiTrocarFlushForces();
  }

  std::string_view kind() const override { return "xitact"; }
  const DeviceLimits& limits() const override { return limits_; }

  void close() override {
    if (!open_) return;
    write(ForceCommand{});  // never leave a motor pushing
    std::lock_guard lock(sdk_mutex);
    if (--sdk_users == 0) xiTrocarRelease();
    open_ = false;
  }

 private:
  int tool_index_;
  bool open_ = false;
  DeviceLimits limits_;  // the defaults are the IHP's (30 N per axis)
};

}  // namespace

bool xitact_available() { return true; }

std::unique_ptr<InstrumentDevice> make_xitact_device(int tool_index, const std::string& /*field*/) {
  return std::make_unique<XitactDevice>(tool_index);
}

#else

bool xitact_available() { return false; }

std::unique_ptr<InstrumentDevice> make_xitact_device(int tool_index, const std::string& field) {
  throw InputError("command line", field,
                   "xitact:" + std::to_string(tool_index) +
                       ": built without the Xitact SDK; configure with -DLAPKNOT_WITH_XITACT=ON -DXITACT_SDK_DIR=...");
}

#endif

}  // namespace lapknot::hw
