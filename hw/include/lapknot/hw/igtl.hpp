#pragma once
// OpenIGTLink input: a TCP client that reads TRANSFORM messages from a bridge next to the real
// hardware (or a tracker) and turns them into DeviceSamples.
//
// Wire format (all big-endian): a 58-byte header -- version u16, type char[12], device name
// char[20], timestamp u64, body size u64, CRC-64 (ECMA-182) of the body u64 -- then the body.
// Header version 1 (protocol v1/v2) bodies are the content itself; header version 2 (protocol v3)
// bodies start with an extended header whose first u16 is its size, and end with metadata, both
// skipped here. Messages used:
//   TRANSFORM  12 float32: rotation columns 0,1,2 then translation in mm. The rotation is R_DT of
//              device.hpp (tool orientation in the trocar frame): direction = R * kTrocarAxis_D
//              = -column 2, roll from column 0 (roll_from_rotation_D). The translation is the tip
//              position in D (origin at the pivot); depth = translation . direction, in m.
//   STRING     (encoding u16, length u16, bytes) with text "jaw=0.42;buttons=3" (either key may be
//              missing): the jaw opening and buttons of the same device name. This is lapknot's
//              convention; standard OpenIGTLink has no jaw.
//   STATUS     code u16 (1 = OK), subcode i64, error name char[20], message: any code other than
//              1 latches a fault until a STATUS with code 1 arrives.
// Other message types, and messages for another device name, are skipped. A decoded message with
// a bad CRC is dropped and that read() returns fault. read() never blocks: it receives what the
// socket holds without waiting, parses in a fixed buffer, and when the connection drops returns
// disconnected and retries connect() (non-blocking) every reconnect_interval_s. write() sends
// nothing: a tracker has no motors, so limits() allows 0 N.
//
// Bounded work (issue 28.11: a peer flooding TRANSFORMs made every read() parse some 10,000
// messages, and the 1 kHz loop ran at 1/8 real time). One read() receives at most kMaxBytesPerRead
// bytes (one fill of the buffer) and walks the headers of the complete messages in them, but
// CRC-checks and decodes at most kMaxDecodedPerRead: of the TRANSFORMs only the newest, the older
// ones being stale (dropped unchecked, counted in stale_transform_count()); STRING and STATUS in
// order, and once the budget is spent the rest waits in the buffer for the next read(), so no
// fault is lost. TCP flow control slows a peer that sends faster than that.
#include <lapknot/hw/device.hpp>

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

}  // namespace igtl

struct IgtlConfig {
  std::string host = "127.0.0.1";
  int port = 18944;             // the OpenIGTLink default port
  std::string device_name;      // empty: accept every device name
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
  void open() override;
  ReadStatus read(double t_now_s, DeviceSample& sample) override;
  void write(const ForceCommand&) override {}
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
  std::uint64_t reconnect_count() const { return reconnects_; }
  // The last STATUS error text (fixed buffer, no allocation in read()).
  std::string last_status_message() const { return std::string(status_message_.data()); }

 private:
  enum class State { closed, connecting, connected };
  void drop_connection();
  bool start_connect();  // false if the attempt failed at once
  bool receive();         // false if the peer has gone
  bool frame_messages();  // false if the stream is not OpenIGTLink
  bool crc_ok(const unsigned char* header, const unsigned char* body, std::size_t body_size);
  void decode_transform(const unsigned char* header, const unsigned char* body, std::size_t body_size);
  void decode_other(std::string_view type, const unsigned char* header, const unsigned char* body,
                    std::size_t body_size);
  std::string source() const;

  IgtlConfig config_;
  sockaddr_storage address_{};  // resolved in open(), reused by every reconnect
  unsigned address_length_ = 0;  // 0: not opened
  int socket_ = -1;
  State state_ = State::closed;
  double last_attempt_s_ = -1e300;
  std::vector<unsigned char> buffer_;  // fixed capacity, allocated in the constructor
  std::size_t buffered_ = 0;
  std::uint64_t skip_bytes_ = 0;  // rest of an oversized message being discarded
  DeviceSample current_;
  bool have_transform_ = false;
  bool new_sample_ = false;
  bool crc_error_this_read_ = false;
  bool status_fault_ = false;
  std::array<char, 128> status_message_{};
  std::uint64_t crc_errors_ = 0;
  std::uint64_t messages_ = 0;
  std::uint64_t reconnects_ = 0;
  std::uint64_t stale_transforms_ = 0;
  ReadWork work_;
};

}  // namespace lapknot::hw
