// Scripted trajectories: JSON keyframes -> trocar coordinates -> C1 cubic Hermite in time.
#include <lapknot/common/error.hpp>
#include <lapknot/common/json_text.hpp>
#include <lapknot/hw/scripted.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

namespace lapknot::hw {

namespace {

using nlohmann::json;

// --- the direction chart: log/exp of the unit sphere at the trocar axis (-z) ---------------------
// u = theta * (d_x, d_y) / |(d_x, d_y)| with theta the angle from the axis; exp is its inverse.
// Smooth everywhere except at the antipode of the axis, far outside any trocar's cone.
std::array<double, 2> sphere_log(const Eigen::Vector3d& d) {
  const double planar = std::hypot(d.x(), d.y());
  const double theta = std::atan2(planar, -d.z());
  // theta / sin(theta) -> 1 as theta -> 0; below 1e-8 the ratio is 1 to double precision.
  const double scale = planar < 1e-8 ? 1.0 : theta / planar;
  return {scale * d.x(), scale * d.y()};
}

Eigen::Vector3d sphere_exp(double u_x, double u_y) {
  const double theta = std::hypot(u_x, u_y);
  // sin(theta)/theta by its series below 1e-4 (error theta^4/120 < 1e-18).
  const double sinc = theta < 1e-4 ? 1.0 - theta * theta / 6.0 : std::sin(theta) / theta;
  return {sinc * u_x, sinc * u_y, -std::cos(theta)};
}

// --- validation helpers: every failure names source, JSON path and the allowed range ------------

struct Checker {
  const std::string& source;

  [[noreturn]] void fail(const std::string& path, const std::string& message) const {
    throw InputError(source, path, message);
  }

  void only_keys(const json& object, const std::string& path, std::initializer_list<const char*> allowed) const {
    if (!object.is_object()) fail(path.empty() ? "(root)" : path, "must be a JSON object");
    for (const auto& item : object.items()) {
      bool known = false;
      for (const char* key : allowed) known = known || item.key() == key;
      if (!known) {
        std::string list;
        for (const char* key : allowed) list += (list.empty() ? "" : ", ") + std::string(key);
        fail(join(path, item.key()), "unknown key; allowed keys: " + list);
      }
    }
  }

  static std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

  double number(const json& value, const std::string& path, double lo, double hi, const std::string& unit) const {
    std::ostringstream range_text;  // not operator+: GCC 12 warns falsely (-Wrestrict) on long chains
    range_text << '[' << lo << ", " << hi << ']' << (unit.empty() ? "" : " ") << unit;
    const std::string range = range_text.str();
    if (!value.is_number()) fail(path, "must be a number in " + range);
    const double x = value.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi) fail(path, "must be a finite number in " + range + ", got " + format(x));
    return x;
  }

  Eigen::Vector3d vector3(const json& value, const std::string& path, const std::string& unit) const {
    if (!value.is_array() || value.size() != 3) fail(path, "must be an array of 3 numbers (" + unit + ")");
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = number(value[i], path + "[" + std::to_string(i) + "]", -1e3, 1e3, unit);
    return v;
  }

  static std::string format(double x) {
    std::ostringstream out;
    out << x;
    return out.str();
  }
};

TrajectoryKeyframe parse_keyframe(const Checker& check, const json& frame, const std::string& path,
                                  const TrajectoryKeyframe& previous, const Eigen::Vector3d* pivot,
                                  const DeviceLimits& limits) {
  check.only_keys(frame, path, {"t", "tip", "trocar", "roll", "jaw", "buttons"});
  TrajectoryKeyframe key = previous;  // roll, jaw and buttons default to the previous keyframe's
  if (!frame.contains("t")) check.fail(path + ".t", "missing; every keyframe needs a time in seconds");
  key.time_s = check.number(frame["t"], path + ".t", -1e6, 1e6, "s");
  const bool has_tip = frame.contains("tip");
  const bool has_trocar = frame.contains("trocar");
  if (has_tip == has_trocar) check.fail(path, "needs exactly one of \"tip\" (with a top-level \"pivot\") or \"trocar\"");
  if (has_tip) {
    if (pivot == nullptr) check.fail(path + ".tip", "a tip position needs a top-level \"pivot\" [x, y, z] in m");
    const Eigen::Vector3d offset = check.vector3(frame["tip"], path + ".tip", "m") - *pivot;
    if (offset.norm() < 1e-6) check.fail(path + ".tip", "must be at least 1e-6 m away from the pivot");
    key.direction_D = offset.normalized();
    key.insertion_depth_m = offset.norm();
  } else {
    const json& trocar = frame["trocar"];
    const std::string tpath = path + ".trocar";
    check.only_keys(trocar, tpath, {"direction", "pitch", "yaw", "depth"});
    const bool has_direction = trocar.contains("direction");
    const bool has_angles = trocar.contains("pitch") || trocar.contains("yaw");
    if (has_direction == has_angles) check.fail(tpath, "needs exactly one of \"direction\" or \"pitch\"+\"yaw\"");
    if (has_direction) {
      const Eigen::Vector3d d = check.vector3(trocar["direction"], tpath + ".direction", "unitless");
      if (d.norm() < 1e-6) check.fail(tpath + ".direction", "must be a non-zero vector (it is normalised on load)");
      key.direction_D = d.normalized();
    } else {
      if (!trocar.contains("pitch") || !trocar.contains("yaw")) check.fail(tpath, "needs both \"pitch\" and \"yaw\"");
      const double half_pi = 1.5707963267948966;
      key.direction_D = direction_from_pitch_yaw(check.number(trocar["pitch"], tpath + ".pitch", -half_pi, half_pi, "rad"),
                                                 check.number(trocar["yaw"], tpath + ".yaw", -half_pi, half_pi, "rad"));
    }
    if (!trocar.contains("depth")) check.fail(tpath + ".depth", "missing; insertion depth in m");
    key.insertion_depth_m = check.number(trocar["depth"], tpath + ".depth", -1e3, 1e3, "m");
  }
  const std::string where = has_tip ? path + ".tip" : path + ".trocar";
  if (key.insertion_depth_m < limits.min_insertion_m || key.insertion_depth_m > limits.max_insertion_m) {
    check.fail(where, "insertion depth " + Checker::format(key.insertion_depth_m) + " m is outside the device's range [" +
                          Checker::format(limits.min_insertion_m) + ", " + Checker::format(limits.max_insertion_m) + "] m");
  }
  const double angle = std::acos(std::clamp(key.direction_D.dot(kTrocarAxis_D), -1.0, 1.0));
  if (angle > limits.max_angle_from_axis_rad) {
    check.fail(where, "direction is " + Checker::format(angle) + " rad from the trocar axis -z; allowed at most " +
                          Checker::format(limits.max_angle_from_axis_rad) + " rad");
  }
  if (frame.contains("roll")) key.roll_rad = check.number(frame["roll"], path + ".roll", -1e3, 1e3, "rad");
  if (frame.contains("jaw")) key.jaw_opening = check.number(frame["jaw"], path + ".jaw", 0.0, 1.0, "");
  if (frame.contains("buttons")) {
    const json& b = frame["buttons"];
    if (!b.is_number_integer() || b.get<std::int64_t>() < 0 || b.get<std::int64_t>() > 0xFFFFFFFFll) {
      check.fail(path + ".buttons", "must be an integer bitmask in [0, 4294967295]");
    }
    key.buttons = static_cast<std::uint32_t>(b.get<std::int64_t>());
  }
  return key;
}

// Catmull-Rom tangent at interior keyframe k (non-uniform spacing), zero at both ends.
double catmull_rom_slope(const std::vector<double>& t, const std::vector<double>& y, std::size_t k) {
  if (k == 0 || k + 1 == t.size()) return 0.0;
  return (y[k + 1] - y[k - 1]) / (t[k + 1] - t[k - 1]);
}

// Fritsch-Carlson monotone tangent: zero at local extrema, so the cubic stays between neighbours.
double monotone_slope(const std::vector<double>& t, const std::vector<double>& y, std::size_t k) {
  if (k == 0 || k + 1 == t.size()) return 0.0;
  const double left = (y[k] - y[k - 1]) / (t[k] - t[k - 1]);
  const double right = (y[k + 1] - y[k]) / (t[k + 1] - t[k]);
  if (left * right <= 0.0) return 0.0;
  // Harmonic mean keeps |slope| <= 3 * min(|left|, |right|): the Fritsch-Carlson sufficient bound.
  return 2.0 * left * right / (left + right);
}

}  // namespace

ScriptedTrajectory::ScriptedTrajectory(std::vector<TrajectoryKeyframe> keyframes, std::string description)
    : keyframes_(std::move(keyframes)), description_(std::move(description)) {
  LAPKNOT_DEMAND(!keyframes_.empty(), "ScriptedTrajectory needs at least one keyframe");
  const std::size_t n = keyframes_.size();
  std::vector<double> times(n);
  std::array<std::vector<double>, kChannels> channel;
  for (auto& c : channel) c.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    LAPKNOT_DEMAND(k == 0 || keyframes_[k].time_s > keyframes_[k - 1].time_s,
                   "ScriptedTrajectory keyframe times must increase strictly");
    times[k] = keyframes_[k].time_s;
    const auto u = sphere_log(keyframes_[k].direction_D);
    channel[0][k] = u[0];
    channel[1][k] = u[1];
    channel[2][k] = keyframes_[k].insertion_depth_m;
    channel[3][k] = keyframes_[k].roll_rad;
    channel[4][k] = keyframes_[k].jaw_opening;
  }
  values_.resize(n);
  slopes_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    for (int c = 0; c < kChannels; ++c) {
      values_[k][c] = channel[c][k];
      slopes_[k][c] = c == 4 ? monotone_slope(times, channel[c], k) : catmull_rom_slope(times, channel[c], k);
    }
  }
}

DeviceSample ScriptedTrajectory::evaluate(double t_s) const {
  DeviceSample sample;
  sample.timestamp_s = t_s;
  const std::size_t n = keyframes_.size();
  const double t = std::clamp(t_s, start_time_s(), end_time_s());
  // Segment k spans [t_k, t_k+1]; upper_bound finds the first keyframe strictly after t.
  const auto after = std::upper_bound(keyframes_.begin(), keyframes_.end(), t,
                                      [](double value, const TrajectoryKeyframe& key) { return value < key.time_s; });
  const std::size_t k = after == keyframes_.begin() ? 0 : std::min<std::size_t>(after - keyframes_.begin() - 1, n - 1);
  Channels y = values_[k];
  if (k + 1 < n) {
    const double h = keyframes_[k + 1].time_s - keyframes_[k].time_s;
    const double s = (t - keyframes_[k].time_s) / h;
    const double s2 = s * s, s3 = s2 * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    for (int c = 0; c < kChannels; ++c) {
      y[c] = h00 * values_[k][c] + h10 * h * slopes_[k][c] + h01 * values_[k + 1][c] + h11 * h * slopes_[k + 1][c];
    }
  }
  sample.direction_D = sphere_exp(y[0], y[1]);
  sample.insertion_depth_m = y[2];
  sample.roll_rad = y[3];
  sample.jaw_opening = std::clamp(y[4], 0.0, 1.0);  // monotone tangents keep it inside; clamp rounds off
  sample.buttons = keyframes_[k].buttons;
  return sample;
}

ScriptedTrajectory parse_trajectory(const std::string& json_text, const std::string& source) {
  const Checker check{source};
  const json root = parse_json_text(json_text, source);
  check.only_keys(root, "", {"description", "pivot", "keyframes"});
  std::string description;
  if (root.contains("description")) {
    if (!root["description"].is_string()) check.fail("description", "must be a string");
    description = root["description"].get<std::string>();
  }
  Eigen::Vector3d pivot;
  const bool has_pivot = root.contains("pivot");
  if (has_pivot) pivot = check.vector3(root["pivot"], "pivot", "m");
  if (!root.contains("keyframes") || !root["keyframes"].is_array() || root["keyframes"].empty()) {
    check.fail("keyframes", "must be a non-empty array of keyframes");
  }
  const DeviceLimits limits;
  std::vector<TrajectoryKeyframe> keyframes;
  TrajectoryKeyframe previous;
  previous.jaw_opening = 0.0;
  for (std::size_t i = 0; i < root["keyframes"].size(); ++i) {
    const std::string path = "keyframes[" + std::to_string(i) + "]";
    TrajectoryKeyframe key =
        parse_keyframe(check, root["keyframes"][i], path, previous, has_pivot ? &pivot : nullptr, limits);
    if (i > 0 && !(key.time_s > previous.time_s)) {
      check.fail(path + ".t", "times must increase strictly: " + Checker::format(key.time_s) + " s is not after " +
                                  Checker::format(previous.time_s) + " s");
    }
    keyframes.push_back(key);
    previous = key;
  }
  return ScriptedTrajectory(std::move(keyframes), std::move(description));
}

ScriptedTrajectory load_trajectory(const std::string& path) {
  return parse_trajectory(read_input_file(path, "trajectory file"), path);
}

ScriptedDevice::ScriptedDevice(ScriptedTrajectory trajectory, DeviceLimits limits)
    : trajectory_(std::move(trajectory)), limits_(limits) {}

ReadStatus ScriptedDevice::read(double t_now_s, DeviceSample& sample) {
  sample = trajectory_.evaluate(t_now_s);
  return t_now_s > trajectory_.end_time_s() ? ReadStatus::end_of_stream : ReadStatus::ok;
}

}  // namespace lapknot::hw
