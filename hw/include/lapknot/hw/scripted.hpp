#pragma once
// A scripted instrument: keyframes from a JSON file (format in docs/devices.md), interpolated in
// time. Used by the demo, the tests and the expert reference trajectories.
//
// Every keyframe is converted to trocar coordinates (direction, depth, roll, jaw) once, at load.
// The direction is interpolated on the sphere through its logarithm about the trocar axis (a 2-D
// chart, the azimuthal equidistant projection): the chart coordinates are interpolated and mapped
// back with the exponential, so the direction stays a unit vector and passes through every
// keyframe exactly. Chart coordinates, depth and roll use cubic Hermite segments with Catmull-Rom
// tangents (C1; zero velocity at the first and last keyframe, so a tool starts and stops at rest).
// The jaw uses monotone (Fritsch-Carlson) tangents so it never leaves [0, 1]. Buttons are a step
// function: the value of the latest keyframe at or before t.
#include <lapknot/hw/device.hpp>

#include <array>
#include <string>
#include <vector>

namespace lapknot::hw {

struct TrajectoryKeyframe {
  double time_s = 0.0;
  Eigen::Vector3d direction_D{0.0, 0.0, -1.0};
  double insertion_depth_m = 0.1;
  double roll_rad = 0.0;
  double jaw_opening = 0.0;
  std::uint32_t buttons = 0;
};

class ScriptedTrajectory {
 public:
  // keyframes: at least one, times strictly increasing (callers validate; asserts here).
  explicit ScriptedTrajectory(std::vector<TrajectoryKeyframe> keyframes, std::string description = {});

  // The sample at time t (clamped to the keyframe range); timestamp_s = t. Allocation-free.
  DeviceSample evaluate(double t_s) const;
  double start_time_s() const { return keyframes_.front().time_s; }
  double end_time_s() const { return keyframes_.back().time_s; }
  const std::vector<TrajectoryKeyframe>& keyframes() const { return keyframes_; }
  const std::string& description() const { return description_; }

 private:
  // Per keyframe: chart coordinates (2), depth, roll, jaw; and the tangent of each (per second).
  static constexpr int kChannels = 5;
  using Channels = std::array<double, kChannels>;
  std::vector<TrajectoryKeyframe> keyframes_;
  std::vector<Channels> values_;
  std::vector<Channels> slopes_;
  std::string description_;
};

// Parses a trajectory. source names the file in errors; every error is an InputError naming
// source, the JSON path (e.g. "keyframes[3].jaw") and what is allowed.
ScriptedTrajectory parse_trajectory(const std::string& json_text, const std::string& source);
ScriptedTrajectory load_trajectory(const std::string& path);

class ScriptedDevice final : public InstrumentDevice {
 public:
  explicit ScriptedDevice(ScriptedTrajectory trajectory, DeviceLimits limits = {});
  void open() override {}
  // t_now is the script's time; past the last keyframe the final pose is held (end_of_stream).
  ReadStatus read(double t_now_s, DeviceSample& sample) override;
  void write(const ForceCommand& command) override { last_command_ = command; }
  std::string_view kind() const override { return "scripted"; }
  const DeviceLimits& limits() const override { return limits_; }
  void close() override {}

  const ForceCommand& last_command() const { return last_command_; }
  const ScriptedTrajectory& trajectory() const { return trajectory_; }

 private:
  ScriptedTrajectory trajectory_;
  DeviceLimits limits_;
  ForceCommand last_command_;
};

}  // namespace lapknot::hw
