// Frame helpers shared by every device, and the spec -> device factory.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/device.hpp>
#include <lapknot/hw/igtl.hpp>
#include <lapknot/hw/replay.hpp>
#include <lapknot/hw/scripted.hpp>
#include <lapknot/hw/xitact.hpp>

#include <Eigen/Geometry>
#include <charconv>
#include <cmath>

namespace lapknot::hw {

Eigen::Vector3d tip_position_D(const DeviceSample& sample) {
  return sample.insertion_depth_m * sample.direction_D;
}

Eigen::Vector3d tip_position(const DeviceSample& sample, const Eigen::Vector3d& p_pivot) {
  return p_pivot + tip_position_D(sample);
}

Eigen::Matrix3d tool_rotation_D(const Eigen::Vector3d& direction_D, double roll_rad) {
  const Eigen::Matrix3d R_min = Eigen::Quaterniond::FromTwoVectors(kTrocarAxis_D, direction_D).toRotationMatrix();
  return Eigen::AngleAxisd(roll_rad, direction_D.normalized()).toRotationMatrix() * R_min;
}

double roll_from_rotation_D(const Eigen::Matrix3d& R_DT) {
  const Eigen::Vector3d direction = (R_DT * kTrocarAxis_D).normalized();
  const Eigen::Vector3d x_reference = Eigen::Quaterniond::FromTwoVectors(kTrocarAxis_D, direction) * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x_tool = R_DT.col(0);
  return std::atan2(x_reference.cross(x_tool).dot(direction), x_reference.dot(x_tool));
}

Eigen::Vector3d direction_from_pitch_yaw(double pitch_rad, double yaw_rad) {
  return {std::cos(pitch_rad) * std::sin(yaw_rad), std::sin(pitch_rad), -std::cos(pitch_rad) * std::cos(yaw_rad)};
}

std::string_view to_string(ReadStatus status) {
  switch (status) {
    case ReadStatus::ok: return "ok";
    case ReadStatus::no_data: return "no_data";
    case ReadStatus::end_of_stream: return "end_of_stream";
    case ReadStatus::disconnected: return "disconnected";
    case ReadStatus::fault: return "fault";
  }
  return "unknown";
}

namespace {

constexpr std::string_view kSpecHelp =
    "expected scripted:PATH, replay:PATH[#STREAM], igtl:HOST:PORT[?force=N][#NAME], igtl-listen:[HOST:]PORT[?force=N][#NAME] "
    "or xitact:N";

// Splits "PATH#FRAGMENT" at the last '#' when the fragment looks like a name (no '/').
std::pair<std::string, std::string> split_fragment(const std::string& text) {
  const auto hash = text.rfind('#');
  if (hash == std::string::npos || text.find('/', hash) != std::string::npos) return {text, {}};
  return {text.substr(0, hash), text.substr(hash + 1)};
}

int parse_int(const std::string& text, const std::string& field, const std::string& what, int lo, int hi) {
  int value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || value < lo || value > hi) {
    throw InputError("command line", field,
                     what + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
                         text + "'");
  }
  return value;
}

}  // namespace

std::unique_ptr<InstrumentDevice> make_device(const std::string& spec, const std::string& field,
                                              const std::string& instrument) {
  const auto colon = spec.find(':');
  if (colon == std::string::npos) {
    throw InputError("command line", field, "device '" + spec + "' has no kind; " + std::string(kSpecHelp));
  }
  const std::string kind = spec.substr(0, colon);
  const std::string rest = spec.substr(colon + 1);
  if (rest.empty()) {
    throw InputError("command line", field, "device '" + spec + "' is missing its argument; " + std::string(kSpecHelp));
  }
  if (kind == "scripted") {
    return std::make_unique<ScriptedDevice>(load_trajectory(rest));
  }
  if (kind == "replay") {
    auto [path, stream] = split_fragment(rest);
    return std::make_unique<ReplayDevice>(path, stream.empty() ? instrument : stream, field);
  }
  if (kind == "igtl" || kind == "igtl-listen") {
    auto [address, name] = split_fragment(rest);
    const bool listen = kind == "igtl-listen";
    // "?force=N": the peer is a bridge to a haptic device that takes up to N newtons back.
    double max_force_N = 0.0;
    if (const auto query = address.find('?'); query != std::string::npos) {
      const std::string option = address.substr(query + 1);
      address.resize(query);
      const std::string prefix = "force=";
      const char* first = option.data() + prefix.size();
      const char* last = option.data() + option.size();
      const auto [end, error] = std::from_chars(first, last, max_force_N);
      if (option.rfind(prefix, 0) != 0 || error != std::errc() || end != last || !(max_force_N > 0.0 && max_force_N <= 30.0)) {
        throw InputError("command line", field,
                         "igtl device '" + spec + "': the only option is ?force=N, the largest force sent back in N, in (0, 30]");
      }
    }
    const auto port_colon = address.rfind(':');
    if ((port_colon == std::string::npos && !listen) || port_colon == 0) {
      throw InputError("command line", field,
                       listen ? "igtl-listen device '" + spec + "' needs [HOST:]PORT, e.g. igtl-listen:18944"
                              : "igtl device '" + spec + "' needs HOST:PORT, e.g. igtl:127.0.0.1:18944");
    }
    IgtlConfig config;
    config.listen = listen;
    // A server listens on every interface unless told otherwise, and gives the person starting
    // the tracker 30 s to connect it.
    config.host = port_colon == std::string::npos ? std::string("0.0.0.0") : address.substr(0, port_colon);
    config.port = parse_int(port_colon == std::string::npos ? address : address.substr(port_colon + 1), field,
                            "igtl port", 1, 65535);
    if (listen) config.connect_timeout_s = 30.0;
    config.limits.max_force_per_axis_N = max_force_N;
    config.limits.max_force_norm_N = max_force_N;
    config.device_name = name;
    return std::make_unique<IgtlDevice>(config);
  }
  if (kind == "xitact") {
    return make_xitact_device(parse_int(rest, field, "xitact tool index", 0, 15), field);
  }
  throw InputError("command line", field, "unknown device kind '" + kind + "'; " + std::string(kSpecHelp));
}

}  // namespace lapknot::hw
