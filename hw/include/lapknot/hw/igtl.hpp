#pragma once
// OpenIGTLink input: a TCP client (or, with IgtlConfig::listen, a server) that reads the pose of one
// tool from a bridge next to the real hardware, or from a tracker, turns it into DeviceSamples, and
// sends the force back. A server takes one peer at a time; when it goes, the next may connect.
//
// Wire format (all big-endian): a 58-byte header -- version u16, type char[12], device name
// char[20], timestamp u64, body size u64, CRC-64 (ECMA-182) of the body u64 -- then the body.
// Header version 1 (protocol v1/v2) bodies are the content itself; header version 2 (protocol v3)
// bodies start with an extended header whose first u16 is its size, and end with metadata, both
// skipped here. Messages read (docs/devices.md, "igtl: OpenIGTLink", says the same for users):
//   TRANSFORM  12 float32: rotation columns 0,1,2 then translation in mm. The rotation is R_DT of
//              device.hpp (tool orientation in the trocar frame): direction = R * kTrocarAxis_D
//              = -column 2, roll from column 0 (roll_from_rotation_D). The translation is the tip
//              position in D (origin at the pivot); depth = translation . direction, in m.
//   POSITION   3 float32 position (mm), then a quaternion (x, y, z, w) of 4 float32, or of 3 (w
//              implied, non-negative), or none: the same pose as TRANSFORM. Without a quaternion
//              the direction is the position's (pivot -> tip) and the roll is kept.
//   TDATA      elements of 70 bytes (name char[20], type u8, reserved u8, 12 float32 as TRANSFORM):
//              the element named NAME, or the first element of a message whose device name is
//              NAME (or of any, when no name is chosen). A type-3 (tip only) element is a POSITION
//              without quaternion.
//   STRING     (encoding u16, length u16, bytes) with text "jaw=0.42;buttons=3;end=1" (any key may
//              be missing): the jaw opening, the buttons and the end-of-attempt button
//              (kEndAttemptButton, kept until a buttons= replaces the mask) of the same device name (lapknot's convention). Until a
//              jaw opening comes (STRING or SENSOR), the grip button (kGripButton) is the jaw:
//              pressed closed (0), released open (1).
//   SENSOR     (count u8, status u8, unit u64, count float64) from the tool's name: the first value
//              is the jaw opening, 0 closed .. 1 open, clamped.
//   STATUS     code u16 (1 = OK), subcode i64, error name char[20], message: any code other than
//              1 latches a fault until a STATUS with code 1 arrives; each change is a message
//              (take_message()) with the text, e.g. "marker occluded".
// Tools by name: with NAME chosen, messages of other device names are skipped (only their names are
// kept, names_seen()); when the pose messages that arrive within name_timeout_s of connecting are
// all other names', read() returns fault and a message lists the names seen. Without NAME the
// first device name that sends a pose is followed and the others are skipped the same way (a
// message says so), so two tools on one connection never read as one tool jumping between them.
// A decoded message with a bad CRC is dropped and that read() returns fault. read() never blocks:
// it receives what the socket holds without waiting, parses in a fixed buffer, and when the
// connection drops returns disconnected and retries connect() (non-blocking) every
// reconnect_interval_s.
//
// Force back: write() sends a SENSOR named force_name() ("NAME-force", or "lapknot-force" without a
// NAME): 3 float64, the tip force in D, N, unit newton; status 0. It never blocks: a message the
// socket cannot take whole is finished on the next write(), and a force that comes while one is
// still pending is dropped (counted). A tracker has no motors, so the default limits() allow 0 N and
// the forces sent are zero; a bridge to a haptic device sets IgtlConfig::limits (spec "?force=N").
//
// Bounded work (issue 28.11: a peer flooding TRANSFORMs made every read() parse some 10,000
// messages, and the 1 kHz loop ran at 1/8 real time). One read() receives at most kMaxBytesPerRead
// bytes (one fill of the buffer) and walks the headers of the complete messages in them, but
// CRC-checks and decodes at most kMaxDecodedPerRead: of the pose messages only the newest, the older
// ones being stale (dropped unchecked, counted in stale_transform_count()); STRING, SENSOR and
// STATUS in order, and once the budget is spent the rest waits in the buffer for the next read(),
// so no fault is lost. TCP flow control slows a peer that sends faster than that.
#include <lapknot/hw/device.hpp>

#include <Eigen/Geometry>

#include <sys/socket.h>

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace lapknot::hw {

namespace igtl {

inline constexpr std::size_t kHeaderBytes = 58;
// The work of one read() (see above): bytes received, and messages CRC-checked and decoded.
inline constexpr std::size_t kMaxBytesPerRead = 1u << 16;
inline constexpr int kMaxDecodedPerRead = 16;

// CRC-64/ECMA-182: polynomial 0x42F0E1EBA9EA3693, MSB first, initial value 0, no final xor.
std::uint64_t crc64(const void* data, std::size_t size);

// Message builders (used by tests and by bridges written against this code). The timestamp is
// OpenIGTLink's 32.32 fixed point seconds.
std::vector<unsigned char> encode_message(const std::string& type, const std::string& device_name,
                                          const std::vector<unsigned char>& body, std::uint64_t timestamp = 0,
                                          std::uint16_t version = 1);
std::vector<unsigned char> encode_transform(const std::string& device_name, const Eigen::Matrix3d& R_DT,
                                            const Eigen::Vector3d& p_tip_D_mm);
std::vector<unsigned char> encode_status(const std::string& device_name, std::uint16_t code, const std::string& message);
std::vector<unsigned char> encode_string(const std::string& device_name, const std::string& text);
// POSITION with its full quaternion (28 bytes), or with `quaternion_values` 3 or 0 (24, 12 bytes).
std::vector<unsigned char> encode_position(const std::string& device_name, const Eigen::Quaterniond& q_DT,
                                           const Eigen::Vector3d& p_tip_D_mm, int quaternion_values = 4);
struct TrackingElement {
  std::string name;
  Eigen::Matrix3d R_DT = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_tip_D_mm = Eigen::Vector3d::Zero();
  std::uint8_t type = 2;  // 1 tracker, 2 6D, 3 3D (tip only), 4 5D
};
std::vector<unsigned char> encode_tdata(const std::string& device_name, const std::vector<TrackingElement>& elements);
// SENSOR: values with an OpenIGTLink unit (kUnitNewton, or 0 for none).
std::vector<unsigned char> encode_sensor(const std::string& device_name, const std::vector<double>& values,
                                         std::uint64_t unit = 0);
// OpenIGTLink's packed unit: prefix in the top 4 bits, then six fields of 10 bits (a 6-bit unit, a
// 4-bit signed exponent), the first at bits 59..50. Newton is the derived unit 0x0B.
inline constexpr std::uint64_t kUnitNewton = ((0x0Bull << 4) | 1ull) << 50;
// The parts of one message, for tests and tools (not used by the device's read()).
struct DecodedMessage {
  std::string type;
  std::string device_name;
  std::vector<unsigned char> body;
  bool crc_ok = false;
};
// Decodes the first message of `bytes`; false if they do not hold a whole one.
bool decode_message(const std::vector<unsigned char>& bytes, DecodedMessage& message, std::size_t* used = nullptr);
// A SENSOR body's unit and values; false if the body is too short for its count.
bool decode_sensor(const std::vector<unsigned char>& body, std::uint64_t& unit, std::vector<double>& values);

}  // namespace igtl

struct IgtlConfig {
  std::string host = "127.0.0.1";
  int port = 18944;             // the OpenIGTLink default port
  std::string device_name;      // empty: follow the first device name that sends a pose
  // With device_name set: how long pose messages of other names alone may arrive after connecting
  // before read() returns fault and a message lists the names seen.
  double name_timeout_s = 2.0;
  std::string force_name;       // the force SENSOR's device name; empty: "<device_name>-force"
  // Server mode (igtl-listen:): listen on host:port (host "0.0.0.0": every interface) and read the
  // peer that connects; open() waits connect_timeout_s for the first one, later ones may come any
  // time. Otherwise a client of host:port.
  bool listen = false;
  double connect_timeout_s = 2.0;
  double reconnect_interval_s = 0.5;
  DeviceLimits limits = tracker_limits();

  static DeviceLimits tracker_limits() {
    DeviceLimits limits;
    limits.max_force_per_axis_N = 0.0;
    limits.max_force_norm_N = 0.0;
    limits.max_roll_torque_Nm = 0.0;
    return limits;
  }
};

class IgtlDevice final : public InstrumentDevice {
 public:
  explicit IgtlDevice(IgtlConfig config);
  ~IgtlDevice() override;
  IgtlDevice(const IgtlDevice&) = delete;
  IgtlDevice& operator=(const IgtlDevice&) = delete;

  // Resolves and connects within connect_timeout_s; throws InputError("igtl:HOST:PORT", ...) if not.
  // In server mode: listens, and waits connect_timeout_s for a peer (InputError("igtl-listen:...")).
  void open() override;
  ReadStatus read(double t_now_s, DeviceSample& sample) override;
  void write(const ForceCommand& command) override;
  std::string_view kind() const override { return "igtl"; }
  const DeviceLimits& limits() const override { return config_.limits; }
  void close() override;

  // What the last read() did: bytes received, message headers walked, messages CRC-checked and
  // decoded (at most igtl::kMaxBytesPerRead and igtl::kMaxDecodedPerRead).
  struct ReadWork {
    std::size_t bytes_received = 0;
    int messages_framed = 0;
    int messages_decoded = 0;
  };

  bool connected() const { return state_ == State::connected; }
  std::uint64_t crc_error_count() const { return crc_errors_; }
  std::uint64_t message_count() const { return messages_; }  // every message framed, decoded or not
  // TRANSFORMs dropped undecoded because a newer one came in the same read().
  std::uint64_t stale_transform_count() const { return stale_transforms_; }
  const ReadWork& last_read_work() const { return work_; }
  // The next message for the person running the session (a STATUS text, a name nobody sends, the
  // other tools on the connection); false when there is none. The loop records each as an event.
  bool take_message(std::string& text) override;
  // Every device name (and TDATA element name) seen on the connection, in order of first arrival
  // (at most kMaxNames; more are not listed).
  static constexpr int kMaxNames = 8;
  std::vector<std::string> names_seen() const;
  // The name whose messages are read: the chosen one, or the one followed (empty before any pose).
  std::string followed_name() const { return std::string(followed_.data()); }
  std::string force_name() const { return std::string(force_name_.data()); }
  std::uint64_t forces_sent() const { return forces_sent_; }
  std::uint64_t forces_dropped() const { return forces_dropped_; }
  std::uint64_t reconnect_count() const { return reconnects_; }
  // The last STATUS error text (fixed buffer, no allocation in read()).
  std::string last_status_message() const { return std::string(status_message_.data()); }

 private:
  enum class State { closed, connecting, connected };
  void drop_connection();
  bool start_connect();  // false if the attempt failed at once
  void open_listener();
  bool accept_peer();  // false if nobody is waiting
  void begin_connection();
  bool receive();         // false if the peer has gone
  bool frame_messages();  // false if the stream is not OpenIGTLink
  bool crc_ok(const unsigned char* header, const unsigned char* body, std::size_t body_size);
  // A pose message of the followed name (or the element of a TDATA that carries it): the offset
  // of its 48 pose bytes in the content, or -1 if the message is not for this tool.
  long pose_offset(std::string_view type, std::string_view name, const unsigned char* header,
                   const unsigned char* body, std::size_t body_size) const;
  void decode_pose(const unsigned char* header, const unsigned char* body, std::size_t body_size);
  void decode_other(std::string_view type, const unsigned char* header, const unsigned char* body,
                    std::size_t body_size);
  bool note_name(std::string_view name);
  void note_names(std::string_view type, std::string_view name, const unsigned char* header, const unsigned char* body,
                  std::size_t body_size);
  void follow(std::string_view name);
  void check_name_timeout(double t_now_s);
  void post_message(const char* text);
  bool flush_force();  // false if the peer has gone
  std::string source() const;

  IgtlConfig config_;
  sockaddr_storage address_{};  // resolved in open(), reused by every reconnect
  unsigned address_length_ = 0;  // 0: not opened
  int socket_ = -1;
  int listener_ = -1;  // server mode only
  State state_ = State::closed;
  double last_attempt_s_ = -1e300;
  std::vector<unsigned char> buffer_;  // fixed capacity, allocated in the constructor
  std::size_t buffered_ = 0;
  std::uint64_t skip_bytes_ = 0;  // rest of an oversized message being discarded
  DeviceSample current_;
  bool have_transform_ = false;
  bool new_sample_ = false;
  bool jaw_from_peer_ = false;  // a SENSOR or STRING jaw= has come: it rules the jaw, not the grip button
  bool crc_error_this_read_ = false;
  bool status_fault_ = false;
  std::array<char, 128> status_message_{};
  using Name = std::array<char, 21>;
  std::array<Name, kMaxNames> names_{};
  int name_count_ = 0;
  Name followed_{};               // the chosen name, or the first that sent a pose
  bool name_chosen_ = false;      // followed_ came from the config
  double connected_at_s_ = -1.0;  // session time of the first read of this connection; <0: not yet
  bool followed_seen_ = false;    // a pose of the followed name on this connection
  bool name_fault_ = false;       // other names only, past name_timeout_s
  // Messages for take_message(): a fixed ring, so read() does not allocate.
  static constexpr int kMaxMessages = 8;
  std::array<std::array<char, 240>, kMaxMessages> messages_text_{};
  int message_first_ = 0, message_count_ = 0;
  std::uint64_t messages_lost_ = 0;
  // The force SENSOR: built in place, sent without blocking.
  Name force_name_{};
  std::array<unsigned char, 58 + 10 + 24> force_message_{};
  std::size_t force_pending_ = 0;  // bytes of force_message_ still to send, from its end
  std::uint64_t forces_sent_ = 0, forces_dropped_ = 0;
  std::uint64_t crc_errors_ = 0;
  std::uint64_t messages_ = 0;
  std::uint64_t reconnects_ = 0;
  std::uint64_t stale_transforms_ = 0;
  ReadWork work_;
};

}  // namespace lapknot::hw
