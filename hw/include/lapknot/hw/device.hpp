#pragma once
// One instrument as the simulator sees it: a sample in (trocar coordinates), a force out, limits as
// data. Every device (scripted, replay, OpenIGTLink, Xitact) implements InstrumentDevice; the loop
// never knows which one it drives.
//
// Frames. D is the device (trocar) frame: origin at the fixed pivot of the trocar, axes fixed to
// the trocar's mount. The trocar's neutral axis, pointing into the body, is kTrocarAxis_D = -z_D.
// A scene places D in its world; with an unrotated trocar D and the world differ only by the pivot.
// The tool's orientation R_DT is the minimal rotation taking the trocar axis to the current
// direction, followed by the roll about that direction (see tool_rotation_D), so roll = 0 has the
// tool's x axis as close to x_D as the direction allows.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace lapknot::hw {

inline const Eigen::Vector3d kTrocarAxis_D{0.0, 0.0, -1.0};

// One reading of one instrument.
struct DeviceSample {
  double timestamp_s = 0.0;                          // session clock at which the sample was taken
  Eigen::Vector3d direction_D{0.0, 0.0, -1.0};       // unit vector pivot -> tip
  double insertion_depth_m = 0.1;                    // signed distance pivot -> tip along direction
  double roll_rad = 0.0;                             // rotation about the direction, see tool_rotation_D
  double jaw_opening = 0.0;                          // 0 closed .. 1 fully open
  std::uint32_t buttons = 0;                         // bit i = button i pressed
};

// Buttons with a meaning to the session (docs/devices.md, "Buttons"): the grip button closes the
// jaw of a device that has none (OpenIGTLink); the end-of-attempt button ends the session as the
// trainee's (as Ctrl-C does).
inline constexpr std::uint32_t kGripButton = 1u << 0;
inline constexpr std::uint32_t kEndAttemptButton = 1u << 3;

// Tip position in D (the pivot is D's origin) and in a frame where the pivot sits at p_pivot.
Eigen::Vector3d tip_position_D(const DeviceSample& sample);
Eigen::Vector3d tip_position(const DeviceSample& sample, const Eigen::Vector3d& p_pivot);
// Tool orientation: minimal rotation kTrocarAxis_D -> direction, then roll about the direction.
Eigen::Matrix3d tool_rotation_D(const Eigen::Vector3d& direction_D, double roll_rad);
// The roll of a tool orientation: r such that tool_rotation_D(R * kTrocarAxis_D, r) == R for a
// rotation R. The direction is R * kTrocarAxis_D = -R.col(2); r is in (-pi, pi].
double roll_from_rotation_D(const Eigen::Matrix3d& R_DT);
// Pitch/yaw convention of the scripted files: d = (cos p sin y, sin p, -cos p cos y).
Eigen::Vector3d direction_from_pitch_yaw(double pitch_rad, double yaw_rad);

// What the simulator sends back to one instrument.
struct ForceCommand {
  Eigen::Vector3d tip_force_D = Eigen::Vector3d::Zero();  // N, force on the user's hand, frame D
  double roll_torque_Nm = 0.0;                             // N m about the tool axis
};

// A device's physical envelope, as data. Defaults are those of a Xitact IHP-class device.
struct DeviceLimits {
  double max_force_per_axis_N = 30.0;    // the driver clamps each axis (30 N seen on Xitact)
  double max_force_norm_N = 30.0;        // and the vector norm
  double max_roll_torque_Nm = 0.2;
  double min_insertion_m = -0.04;        // tool may be pulled back behind the pivot
  double max_insertion_m = 0.32;
  double max_angle_from_axis_rad = 1.2;  // cone half-angle about kTrocarAxis_D (~69 degrees)
  double max_tip_speed_m_per_s = 3.0;    // faster than a hand moves: a jump, not a motion
  double max_roll_speed_rad_per_s = 40.0;
};

// ReadStatus says what the last read() did; the sample argument is always left valid (a device
// that has nothing new leaves it untouched).
enum class ReadStatus : std::uint8_t {
  ok = 0,             // a new sample
  no_data = 1,        // nothing new since the last read (the guard counts this towards "stale")
  end_of_stream = 2,  // scripted/replay: past the end; the sample holds the final pose
  disconnected = 3,   // the device is gone (the guard holds the pose, the force ramps to zero)
  fault = 4,          // the device reports an error or sent corrupt data
};
std::string_view to_string(ReadStatus status);

class InstrumentDevice {
 public:
  virtual ~InstrumentDevice() = default;
  // Acquires the device; throws lapknot::InputError if it cannot be used at all.
  virtual void open() = 0;
  // Never blocks, never throws, never allocates after open().
  virtual ReadStatus read(double t_now_s, DeviceSample& sample) = 0;
  virtual void write(const ForceCommand& command) = 0;
  virtual std::string_view kind() const = 0;  // "scripted", "replay", "igtl", "xitact"
  virtual const DeviceLimits& limits() const = 0;
  virtual void close() = 0;
  // A message the device has for the person running the session (a tracker's STATUS text, a tool
  // name nobody sends): true with the text while there is one. The loop records each as an event
  // (EventKind::custom, kDeviceMessageEvent). Called after read(); rare, so it may allocate.
  virtual bool take_message(std::string& text) {
    (void)text;
    return false;
  }
};

// Builds a device from a spec:
//   scripted:PATH             keyframes in JSON (docs/devices.md)
//   replay:PATH[#STREAM]      a recording; STREAM is an instrument name or index, default `instrument`
//   igtl:HOST:PORT[?force=N][#NAME]  OpenIGTLink client (TRANSFORM, POSITION, TDATA); NAME is the
//                             tool's name; ?force=N: the peer takes up to N newtons back (else 0)
//   igtl-listen:[HOST:]PORT[?force=N][#NAME]  the same as a server (HOST 0.0.0.0 by default)
//   xitact:N                  Xitact IHP tool N (only in builds with the vendor SDK)
// field names the option the spec came from ("--left"), for the error; instrument is the
// instrument's name in the session ("left"/"right"), used as the default replay stream.
// Bad specs and unreadable files throw lapknot::InputError("command line", field, ...) or
// InputError(file, json path, ...).
std::unique_ptr<InstrumentDevice> make_device(const std::string& spec, const std::string& field = "device",
                                              const std::string& instrument = "");

}  // namespace lapknot::hw
