// OpenIGTLink input (TRANSFORM, POSITION, TDATA, STRING, SENSOR, STATUS) and force output (SENSOR)
// over TCP (design in igtl.hpp).
#include <lapknot/common/error.hpp>
#include <lapknot/hw/igtl.hpp>

#include <Eigen/Geometry>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string_view>

namespace lapknot::hw {

namespace igtl {

namespace {

constexpr std::array<std::uint64_t, 256> make_crc64_table() {
  std::array<std::uint64_t, 256> table{};
  for (std::uint64_t n = 0; n < 256; ++n) {
    std::uint64_t c = n << 56;
    for (int bit = 0; bit < 8; ++bit) c = (c & (1ull << 63)) ? (c << 1) ^ 0x42F0E1EBA9EA3693ull : c << 1;
    table[n] = c;
  }
  return table;
}
constexpr auto kCrc64Table = make_crc64_table();

// resize-then-index rather than push_back: GCC 12 warns falsely (-Wstringop-overflow) on the latter.
void put_be(std::vector<unsigned char>& out, std::uint64_t value, int bytes) {
  const std::size_t at = out.size();
  out.resize(at + static_cast<std::size_t>(bytes));
  for (int i = 0; i < bytes; ++i) out[at + i] = static_cast<unsigned char>(value >> (8 * (bytes - 1 - i)));
}

void put_bytes(std::vector<unsigned char>& out, const void* data, std::size_t size) {
  const std::size_t at = out.size();
  out.resize(at + size);
  if (size > 0) std::memcpy(out.data() + at, data, size);
}

std::uint64_t get_be(const unsigned char* in, int bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | in[i];
  return value;
}

float get_be_float(const unsigned char* in) { return std::bit_cast<float>(static_cast<std::uint32_t>(get_be(in, 4))); }

void put_fixed_text(std::vector<unsigned char>& out, const std::string& text, std::size_t width) {
  const std::size_t at = out.size();
  out.resize(at + width, 0);
  std::memcpy(out.data() + at, text.data(), std::min(width, text.size()));
}

// A char[width] field up to its first NUL.
std::string_view fixed_text(const unsigned char* in, std::size_t width) {
  const auto* text = reinterpret_cast<const char*>(in);
  return {text, static_cast<std::size_t>(std::find(text, text + width, '\0') - text)};
}

}  // namespace

std::uint64_t crc64(const void* data, std::size_t size) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::uint64_t c = 0;
  for (std::size_t i = 0; i < size; ++i) c = kCrc64Table[((c >> 56) ^ bytes[i]) & 0xFFu] ^ (c << 8);
  return c;
}

std::vector<unsigned char> encode_message(const std::string& type, const std::string& device_name,
                                          const std::vector<unsigned char>& body, std::uint64_t timestamp,
                                          std::uint16_t version) {
  std::vector<unsigned char> out;
  out.reserve(kHeaderBytes + body.size());
  put_be(out, version, 2);
  put_fixed_text(out, type, 12);
  put_fixed_text(out, device_name, 20);
  put_be(out, timestamp, 8);
  put_be(out, body.size(), 8);
  put_be(out, crc64(body.data(), body.size()), 8);
  put_bytes(out, body.data(), body.size());
  return out;
}

std::vector<unsigned char> encode_transform(const std::string& device_name, const Eigen::Matrix3d& R_DT,
                                            const Eigen::Vector3d& p_tip_D_mm) {
  std::vector<unsigned char> body;
  auto put_float = [&](double v) { put_be(body, std::bit_cast<std::uint32_t>(static_cast<float>(v)), 4); };
  for (int column = 0; column < 3; ++column) {
    for (int row = 0; row < 3; ++row) put_float(R_DT(row, column));
  }
  for (int k = 0; k < 3; ++k) put_float(p_tip_D_mm[k]);
  return encode_message("TRANSFORM", device_name, body);
}

std::vector<unsigned char> encode_status(const std::string& device_name, std::uint16_t code, const std::string& message) {
  std::vector<unsigned char> body;
  put_be(body, code, 2);
  put_be(body, 0, 8);  // subcode
  put_fixed_text(body, code == 1 ? "" : "ERROR", 20);
  put_bytes(body, message.c_str(), message.size() + 1);  // with its NUL
  return encode_message("STATUS", device_name, body);
}

std::vector<unsigned char> encode_string(const std::string& device_name, const std::string& text) {
  std::vector<unsigned char> body;
  put_be(body, 3, 2);  // IANA MIBenum 3: US-ASCII
  put_be(body, text.size(), 2);
  put_bytes(body, text.data(), text.size());
  return encode_message("STRING", device_name, body);
}

std::vector<unsigned char> encode_position(const std::string& device_name, const Eigen::Quaterniond& q_DT,
                                           const Eigen::Vector3d& p_tip_D_mm, int quaternion_values) {
  std::vector<unsigned char> body;
  auto put_float = [&](double v) { put_be(body, std::bit_cast<std::uint32_t>(static_cast<float>(v)), 4); };
  for (int k = 0; k < 3; ++k) put_float(p_tip_D_mm[k]);
  // With 3 values the receiver takes w >= 0, so send the quaternion of that sign (same rotation).
  const Eigen::Quaterniond q = quaternion_values == 3 && q_DT.w() < 0 ? Eigen::Quaterniond(-q_DT.coeffs()) : q_DT;
  if (quaternion_values >= 3) {
    put_float(q.x());
    put_float(q.y());
    put_float(q.z());
  }
  if (quaternion_values == 4) put_float(q.w());
  return encode_message("POSITION", device_name, body);
}

std::vector<unsigned char> encode_tdata(const std::string& device_name, const std::vector<TrackingElement>& elements) {
  std::vector<unsigned char> body;
  auto put_float = [&](double v) { put_be(body, std::bit_cast<std::uint32_t>(static_cast<float>(v)), 4); };
  for (const TrackingElement& e : elements) {
    put_fixed_text(body, e.name, 20);
    put_be(body, e.type, 1);
    put_be(body, 0, 1);  // reserved
    for (int column = 0; column < 3; ++column) {
      for (int row = 0; row < 3; ++row) put_float(e.R_DT(row, column));
    }
    for (int k = 0; k < 3; ++k) put_float(e.p_tip_D_mm[k]);
  }
  return encode_message("TDATA", device_name, body);
}

std::vector<unsigned char> encode_sensor(const std::string& device_name, const std::vector<double>& values,
                                         std::uint64_t unit) {
  std::vector<unsigned char> body;
  put_be(body, values.size(), 1);
  put_be(body, 0, 1);  // status
  put_be(body, unit, 8);
  for (double v : values) put_be(body, std::bit_cast<std::uint64_t>(v), 8);
  return encode_message("SENSOR", device_name, body);
}

bool decode_message(const std::vector<unsigned char>& bytes, DecodedMessage& message, std::size_t* used) {
  if (bytes.size() < kHeaderBytes) return false;
  const std::uint64_t body_size = get_be(bytes.data() + 42, 8);
  if (bytes.size() - kHeaderBytes < body_size) return false;
  message.type = std::string(fixed_text(bytes.data() + 2, 12));
  message.device_name = std::string(fixed_text(bytes.data() + 14, 20));
  message.body.assign(bytes.begin() + kHeaderBytes, bytes.begin() + kHeaderBytes + static_cast<long>(body_size));
  message.crc_ok = crc64(message.body.data(), message.body.size()) == get_be(bytes.data() + 50, 8);
  if (used != nullptr) *used = kHeaderBytes + static_cast<std::size_t>(body_size);
  return true;
}

bool decode_sensor(const std::vector<unsigned char>& body, std::uint64_t& unit, std::vector<double>& values) {
  if (body.size() < 10) return false;
  const std::size_t count = body[0];
  if (body.size() < 10 + 8 * count) return false;
  unit = get_be(body.data() + 2, 8);
  values.resize(count);
  for (std::size_t i = 0; i < count; ++i) values[i] = std::bit_cast<double>(get_be(body.data() + 10 + 8 * i, 8));
  return true;
}

}  // namespace igtl

namespace {

constexpr std::size_t kBufferBytes = igtl::kMaxBytesPerRead;  // one read() receives at most one fill
constexpr int kMaxReceivesPerRead = 16;  // recv() calls to fill it (loopback gives all at once)
constexpr std::uint64_t kMaxBodyBytes = 1ull << 30;  // larger than any real message: garbage

bool set_non_blocking(int fd) {
  const int flags = fcntl(fd, F_GETFL, 0);
  return flags >= 0 && fcntl(fd, F_SETFL, flags | O_NONBLOCK) == 0;
}

// Parses "jaw=0.42;buttons=3;end=1" into the sample; unknown keys and bad numbers are ignored.
// Returns true when it held a jaw opening.
bool apply_string_message(std::string_view text, DeviceSample& sample) {
  bool jaw_given = false;
  while (!text.empty()) {
    const auto end = text.find(';');
    const std::string_view item = text.substr(0, end);
    const auto equals = item.find('=');
    if (equals != std::string_view::npos) {
      const std::string_view key = item.substr(0, equals), value = item.substr(equals + 1);
      if (key == "jaw") {
        double jaw = 0.0;
        const auto [p, error] = std::from_chars(value.data(), value.data() + value.size(), jaw);
        if (error == std::errc() && std::isfinite(jaw)) {
          sample.jaw_opening = std::clamp(jaw, 0.0, 1.0);
          jaw_given = true;
        }
      } else if (key == "buttons") {
        std::uint32_t buttons = 0;
        const auto [p, error] = std::from_chars(value.data(), value.data() + value.size(), buttons);
        if (error == std::errc()) sample.buttons = buttons;
      } else if (key == "end") {
        // The end-of-attempt button, kept until a buttons= replaces the mask (a person asks once; the
        // session ends at the next tick).
        if (value == "1") sample.buttons |= kEndAttemptButton;
      }
    }
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
  return jaw_given;
}

// Strips a protocol v3 body (header version 2) to its content: extended header (its size first),
// content, metadata header and metadata. False if the sizes do not fit.
bool content_of(const unsigned char* header, const unsigned char*& body, std::size_t& body_size) {
  if (igtl::get_be(header, 2) < 2) return true;
  if (body_size < 12) return false;
  const std::size_t extended = igtl::get_be(body, 2);
  const std::size_t metadata = igtl::get_be(body + 2, 2) + igtl::get_be(body + 4, 4);
  if (extended < 12 || extended + metadata > body_size) return false;
  body += extended;
  body_size -= extended + metadata;
  return true;
}

// A device name into a char[20] field (+ NUL); longer names are cut, as on the wire.
template <std::size_t N>
void copy_name(std::string_view name, std::array<char, N>& out) {
  out.fill('\0');
  std::copy_n(name.data(), std::min(name.size(), N - 1), out.begin());
}

bool is_pose_type(std::string_view type) { return type == "TRANSFORM" || type == "POSITION" || type == "TDATA"; }

constexpr std::size_t kTdataElementBytes = 70;  // name char[20], type u8, reserved u8, 12 float32

}  // namespace

IgtlDevice::IgtlDevice(IgtlConfig config) : config_(std::move(config)), buffer_(kBufferBytes) {
  copy_name(config_.device_name, followed_);
  name_chosen_ = !config_.device_name.empty();
  std::string force_name = config_.force_name;
  if (force_name.empty()) {
    force_name = config_.device_name.empty() ? std::string("lapknot") : config_.device_name;
    force_name.append("-force");
  }
  copy_name(force_name, force_name_);
  // The force message's fixed parts: header (its CRC filled per write), count 3, status 0, newton.
  const auto message = igtl::encode_sensor(force_name_.data(), {0.0, 0.0, 0.0}, igtl::kUnitNewton);
  std::copy(message.begin(), message.end(), force_message_.begin());
}

IgtlDevice::~IgtlDevice() { close(); }

std::string IgtlDevice::source() const {
  std::string text = config_.listen ? "igtl-listen:" : "igtl:";
  text.append(config_.host).append(":").append(std::to_string(config_.port));
  return text;
}

void IgtlDevice::open() {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = config_.listen ? AI_PASSIVE : 0;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(config_.port);
  if (const int rc = getaddrinfo(config_.host.c_str(), port.c_str(), &hints, &found); rc != 0 || found == nullptr) {
    throw InputError(source(), "host", std::string("cannot resolve the host: ") + gai_strerror(rc));
  }
  std::memcpy(&address_, found->ai_addr, found->ai_addrlen);
  address_length_ = static_cast<unsigned>(found->ai_addrlen);
  freeaddrinfo(found);
  if (config_.listen) {
    open_listener();
    return;
  }

  if (!start_connect()) throw InputError(source(), "connect", std::string("cannot connect: ") + std::strerror(errno));
  if (state_ == State::connecting) {
    pollfd waiting{socket_, POLLOUT, 0};
    const int ready = poll(&waiting, 1, static_cast<int>(config_.connect_timeout_s * 1000));
    int error = 0;
    socklen_t length = sizeof error;
    if (ready <= 0 || getsockopt(socket_, SOL_SOCKET, SO_ERROR, &error, &length) != 0 || error != 0) {
      drop_connection();
      throw InputError(source(), "connect",
                       ready <= 0 ? "no answer within " + std::to_string(config_.connect_timeout_s) + " s"
                                  : std::string("cannot connect: ") + std::strerror(error));
    }
    state_ = State::connected;
  }
}

// Server mode: listen on the port, and wait up to connect_timeout_s for the first peer, so that a
// session does not start with nobody on the other end.
void IgtlDevice::open_listener() {
  listener_ = ::socket(address_.ss_family, SOCK_STREAM, 0);
  const int one = 1;
  if (listener_ < 0 || setsockopt(listener_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
      ::bind(listener_, reinterpret_cast<const sockaddr*>(&address_), address_length_) != 0 || ::listen(listener_, 1) != 0 ||
      !set_non_blocking(listener_)) {
    const int saved = errno;
    close();
    throw InputError(source(), "listen", std::string("cannot listen: ") + std::strerror(saved));
  }
  pollfd waiting{listener_, POLLIN, 0};
  if (poll(&waiting, 1, static_cast<int>(config_.connect_timeout_s * 1000)) <= 0 || !accept_peer()) {
    close();
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%g", config_.connect_timeout_s);
    std::string text = "no peer connected within ";
    text.append(seconds).append(" s");
    throw InputError(source(), "listen", text);
  }
}

bool IgtlDevice::accept_peer() {
  const int peer = ::accept4(listener_, nullptr, nullptr, SOCK_NONBLOCK);
  if (peer < 0) return false;
  socket_ = peer;
  begin_connection();
  state_ = State::connected;
  return true;
}

// What a new connection starts with, either way round.
void IgtlDevice::begin_connection() {
  const int one = 1;
  setsockopt(socket_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);  // small messages at 1 kHz
  buffered_ = 0;
  skip_bytes_ = 0;
  status_fault_ = false;  // a new connection is a new session of the bridge
  connected_at_s_ = -1.0;
  followed_seen_ = false;
  name_fault_ = false;
  force_pending_ = 0;
}

bool IgtlDevice::start_connect() {
  socket_ = ::socket(address_.ss_family, SOCK_STREAM, 0);
  if (socket_ < 0 || !set_non_blocking(socket_)) {
    drop_connection();
    return false;
  }
  begin_connection();
  if (::connect(socket_, reinterpret_cast<const sockaddr*>(&address_), address_length_) == 0) {
    state_ = State::connected;
    return true;
  }
  if (errno == EINPROGRESS) {
    state_ = State::connecting;
    return true;
  }
  const int saved = errno;
  drop_connection();
  errno = saved;
  return false;
}

void IgtlDevice::drop_connection() {
  if (socket_ >= 0) ::close(socket_);
  socket_ = -1;
  state_ = State::closed;
  buffered_ = 0;
  skip_bytes_ = 0;
}

void IgtlDevice::close() {
  drop_connection();
  if (listener_ >= 0) ::close(listener_);
  listener_ = -1;
  address_length_ = 0;
}

bool IgtlDevice::crc_ok(const unsigned char* header, const unsigned char* body, std::size_t body_size) {
  ++work_.messages_decoded;
  if (igtl::crc64(body, body_size) == igtl::get_be(header + 50, 8)) return true;
  ++crc_errors_;
  crc_error_this_read_ = true;
  return false;
}

long IgtlDevice::pose_offset(std::string_view type, std::string_view name, const unsigned char* header,
                             const unsigned char* body, std::size_t body_size) const {
  if (!content_of(header, body, body_size)) return -1;
  const std::string_view followed(followed_.data());
  const bool named = followed.empty() || name == followed;
  if (type == "TRANSFORM") return named && body_size >= 48 ? 0 : -1;
  if (type == "POSITION") return named && body_size >= 12 ? 0 : -1;
  // TDATA: the first element of a message of the followed name, else the element of that name.
  if (body_size < kTdataElementBytes) return -1;
  if (named) return 22;
  for (std::size_t at = 0; at + kTdataElementBytes <= body_size; at += kTdataElementBytes) {
    if (igtl::fixed_text(body + at, 20) == followed) return static_cast<long>(at + 22);
  }
  return -1;
}

void IgtlDevice::decode_pose(const unsigned char* header, const unsigned char* body, std::size_t body_size) {
  const std::string_view type = igtl::fixed_text(header + 2, 12);
  const std::string_view name = igtl::fixed_text(header + 14, 20);
  const long offset = pose_offset(type, name, header, body, body_size);
  if (!crc_ok(header, body, body_size) || !content_of(header, body, body_size) || offset < 0) return;
  const unsigned char* pose = body + offset;
  const std::size_t pose_bytes = body_size - static_cast<std::size_t>(offset);
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_mm;
  bool have_rotation = true;
  if (type == "POSITION") {
    for (int k = 0; k < 3; ++k) p_mm[k] = igtl::get_be_float(pose + 4 * k);
    if (pose_bytes >= 24) {
      const double x = igtl::get_be_float(pose + 12), y = igtl::get_be_float(pose + 16), z = igtl::get_be_float(pose + 20);
      const double w = pose_bytes >= 28 ? double(igtl::get_be_float(pose + 24)) : std::sqrt(std::max(0.0, 1.0 - x * x - y * y - z * z));
      const Eigen::Quaterniond q(w, x, y, z);
      const double norm = q.norm();
      // A zero quaternion stays non-finite on purpose: the guard reports it as not_finite.
      R = Eigen::Quaterniond(Eigen::Vector4d(q.coeffs() / norm)).toRotationMatrix();
    } else {
      have_rotation = false;
    }
  } else {
    for (int column = 0; column < 3; ++column) {
      for (int row = 0; row < 3; ++row) R(row, column) = igtl::get_be_float(pose + 4 * (3 * column + row));
    }
    for (int k = 0; k < 3; ++k) p_mm[k] = igtl::get_be_float(pose + 36 + 4 * k);
    have_rotation = !(type == "TDATA" && pose[-2] == 3);  // a 3D element: only its tip is defined
  }
  if (have_rotation) {
    // Non-finite values pass through on purpose: the guard reports them as not_finite.
    const Eigen::Vector3d axis = R * kTrocarAxis_D;
    const double norm = axis.norm();
    current_.direction_D = norm > 0.0 ? Eigen::Vector3d(axis / norm) : axis;
    current_.insertion_depth_m = 1e-3 * p_mm.dot(current_.direction_D);
    current_.roll_rad = roll_from_rotation_D(R);
  } else {
    // The tip alone: with the pivot at D's origin the direction is the tip's; the roll is kept.
    const double norm = p_mm.norm();
    current_.direction_D = norm > 0.0 ? Eigen::Vector3d(p_mm / norm) : kTrocarAxis_D;
    current_.insertion_depth_m = 1e-3 * norm;
  }
  have_transform_ = true;
  new_sample_ = true;
  followed_seen_ = true;
  name_fault_ = false;
}

void IgtlDevice::decode_other(std::string_view type, const unsigned char* header, const unsigned char* body,
                              std::size_t body_size) {
  if (!crc_ok(header, body, body_size) || !content_of(header, body, body_size)) return;
  if (type == "STRING" && body_size >= 4) {
    const std::size_t length = std::min<std::size_t>(igtl::get_be(body + 2, 2), body_size - 4);
    jaw_from_peer_ = apply_string_message({reinterpret_cast<const char*>(body + 4), length}, current_) || jaw_from_peer_;
    // A pure tracker has no jaw: until the peer sends one, the grip button (button 0) holds it
    // closed while pressed and open when released (docs/devices.md, "Jaw and buttons").
    if (!jaw_from_peer_) current_.jaw_opening = (current_.buttons & kGripButton) != 0 ? 0.0 : 1.0;
    new_sample_ = new_sample_ || have_transform_;
  } else if (type == "SENSOR" && body_size >= 18 && body[0] >= 1) {
    const double jaw = std::bit_cast<double>(igtl::get_be(body + 10, 8));
    if (std::isfinite(jaw)) {
      current_.jaw_opening = std::clamp(jaw, 0.0, 1.0);
      jaw_from_peer_ = true;
      new_sample_ = new_sample_ || have_transform_;
    }
  } else if (type == "STATUS" && body_size >= 30) {
    const bool fault = igtl::get_be(body, 2) != 1;
    const std::size_t length = std::min(body_size - 30, status_message_.size() - 1);
    std::array<char, 128> text{};
    std::copy_n(body + 30, length, text.begin());
    const bool changed = fault != status_fault_ || std::strcmp(text.data(), status_message_.data()) != 0;
    status_fault_ = fault;
    status_message_ = text;
    if (changed) {
      char line[240];
      const std::string_view name = igtl::fixed_text(header + 14, 20);
      if (fault) {
        const std::string_view error_name = igtl::fixed_text(body + 10, 20);
        std::snprintf(line, sizeof line, "igtl: STATUS from '%.*s': code %u (%.*s): %s", static_cast<int>(name.size()),
                      name.data(), static_cast<unsigned>(igtl::get_be(body, 2)), static_cast<int>(error_name.size()),
                      error_name.data(), text.data());
      } else {
        std::snprintf(line, sizeof line, "igtl: STATUS from '%.*s': OK%s%s", static_cast<int>(name.size()), name.data(),
                      text[0] != '\0' ? ": " : "", text.data());
      }
      post_message(line);
    }
  }
}

void IgtlDevice::post_message(const char* text) {
  if (message_count_ == kMaxMessages) {
    ++messages_lost_;
    return;
  }
  auto& slot = messages_text_[(message_first_ + message_count_) % kMaxMessages];
  // Cut to the slot (a copy, not a format: GCC cannot see every caller's line fits and warns).
  const std::size_t length = strnlen(text, slot.size() - 1);
  std::memcpy(slot.data(), text, length);
  slot[length] = '\0';
  ++message_count_;
}

bool IgtlDevice::take_message(std::string& text) {
  if (message_count_ == 0) return false;
  text = messages_text_[message_first_].data();
  message_first_ = (message_first_ + 1) % kMaxMessages;
  --message_count_;
  return true;
}

std::vector<std::string> IgtlDevice::names_seen() const {
  std::vector<std::string> names;
  for (int i = 0; i < name_count_; ++i) names.emplace_back(names_[i].data());
  return names;
}

// Remembers a device (or TDATA element) name; true if it is new.
bool IgtlDevice::note_name(std::string_view name) {
  for (int i = 0; i < name_count_; ++i) {
    if (name == names_[i].data()) return false;
  }
  if (name_count_ == kMaxNames) return false;
  copy_name(name, names_[name_count_++]);
  return true;
}

// The names on the connection, and the other tools: when the followed name was not chosen, each
// new device name is announced, since it is probably the other tool of a two-tool tracker.
void IgtlDevice::note_names(std::string_view type, std::string_view name, const unsigned char* header,
                            const unsigned char* body, std::size_t body_size) {
  if (note_name(name) && !name_chosen_ && followed_[0] != '\0' && name != followed_.data()) {
    char line[240];
    std::snprintf(line, sizeof line, "igtl: ignoring device '%.*s' on the connection (following '%s'; choose with #NAME)",
                  static_cast<int>(name.size()), name.data(), followed_.data());
    post_message(line);
  }
  if (type != "TDATA" || !content_of(header, body, body_size)) return;
  for (std::size_t at = 0; at + kTdataElementBytes <= body_size; at += kTdataElementBytes) {
    note_name(igtl::fixed_text(body + at, 20));
  }
}

// Without a chosen name, the first device name that sends a pose is the tool.
void IgtlDevice::follow(std::string_view name) {
  copy_name(name, followed_);
  char line[240];
  std::snprintf(line, sizeof line, "igtl: following device '%s', the first to send a pose (choose one with #NAME)",
                followed_.data());
  post_message(line);
}

void IgtlDevice::check_name_timeout(double t_now_s) {
  if (!name_chosen_ || followed_seen_ || name_fault_ || connected_at_s_ < 0.0) return;
  if (t_now_s - connected_at_s_ < config_.name_timeout_s) return;
  const std::string_view followed(followed_.data());
  char seen[200] = {0};
  int others = 0;
  for (int i = 0; i < name_count_; ++i) {
    if (followed == names_[i].data()) continue;
    const std::size_t at = std::strlen(seen);
    std::snprintf(seen + at, sizeof seen - at, "%s'%s'", others > 0 ? ", " : "", names_[i].data());
    ++others;
  }
  if (others == 0) return;  // nothing at all arrives: that is a stale device, not a wrong name
  name_fault_ = true;
  char line[512];  // room for the name and every name seen (seen[] holds 200)
  std::snprintf(line, sizeof line, "igtl: no pose from device '%s' within %g s; names seen on the connection: %s",
                followed_.data(), config_.name_timeout_s, seen);
  post_message(line);
}

bool IgtlDevice::receive() {
  for (int attempt = 0; attempt < kMaxReceivesPerRead && buffered_ < buffer_.size(); ++attempt) {
    const ssize_t got = ::recv(socket_, buffer_.data() + buffered_, buffer_.size() - buffered_, MSG_DONTWAIT);
    if (got == 0 || (got < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) return false;
    if (got < 0) break;  // drained
    buffered_ += static_cast<std::size_t>(got);
    work_.bytes_received += static_cast<std::size_t>(got);
  }
  return true;
}

bool IgtlDevice::frame_messages() {
  std::size_t at = 0;
  const unsigned char* newest_transform = nullptr;
  std::size_t newest_transform_body = 0;
  // One decode is kept for the newest pose; STRING, SENSOR and STATUS are decoded in order with the
  // rest, and past the budget the remaining messages wait in the buffer for the next read().
  while (work_.messages_decoded < igtl::kMaxDecodedPerRead - 1) {
    if (skip_bytes_ > 0) {
      const std::size_t skipped = static_cast<std::size_t>(std::min<std::uint64_t>(skip_bytes_, buffered_ - at));
      at += skipped;
      skip_bytes_ -= skipped;
      if (skip_bytes_ > 0) break;
    }
    if (buffered_ - at < igtl::kHeaderBytes) break;
    const unsigned char* header = buffer_.data() + at;
    const std::uint64_t version = igtl::get_be(header, 2);
    const std::uint64_t body_size = igtl::get_be(header + 42, 8);
    if (version < 1 || version > 2 || body_size > kMaxBodyBytes) {
      // Not OpenIGTLink, or a version we cannot frame: the stream cannot be resynchronised.
      crc_error_this_read_ = true;
      return false;
    }
    if (body_size > buffer_.size() - igtl::kHeaderBytes) {  // an IMAGE or similar: not for us
      ++messages_;
      ++work_.messages_framed;
      at += igtl::kHeaderBytes;
      skip_bytes_ = body_size;
      continue;
    }
    if (buffered_ - at < igtl::kHeaderBytes + body_size) break;
    ++messages_;
    ++work_.messages_framed;
    at += igtl::kHeaderBytes + static_cast<std::size_t>(body_size);
    const std::string_view type = igtl::fixed_text(header + 2, 12);
    const std::string_view name = igtl::fixed_text(header + 14, 20);
    const unsigned char* body = header + igtl::kHeaderBytes;
    const auto body_bytes = static_cast<std::size_t>(body_size);
    note_names(type, name, header, body, body_bytes);
    if (is_pose_type(type)) {
      if (followed_[0] == '\0' && !name.empty()) follow(name);  // a nameless pose is followed unnamed
      if (pose_offset(type, name, header, body, body_bytes) < 0) continue;
      if (newest_transform != nullptr) ++stale_transforms_;
      newest_transform = header;
      newest_transform_body = body_bytes;
    } else if ((type == "STRING" || type == "STATUS" || type == "SENSOR") &&
               (followed_[0] == '\0' || name == followed_.data())) {
      decode_other(type, header, body, body_bytes);
    }
  }
  if (newest_transform != nullptr) {
    decode_pose(newest_transform, newest_transform + igtl::kHeaderBytes, newest_transform_body);
  }
  // Keep the partial rest (and what the budget left) at the front.
  std::memmove(buffer_.data(), buffer_.data() + at, buffered_ - at);
  buffered_ -= at;
  return true;
}

ReadStatus IgtlDevice::read(double t_now_s, DeviceSample& sample) {
  work_ = {};
  if (address_length_ == 0) return ReadStatus::disconnected;  // never opened, or closed
  if (state_ == State::closed && listener_ >= 0) {
    // Server mode: the next peer may connect at any time (accepting is cheap: no throttle).
    if (!accept_peer()) return ReadStatus::disconnected;
    ++reconnects_;
  }
  if (state_ == State::closed) {
    if (t_now_s - last_attempt_s_ < config_.reconnect_interval_s) return ReadStatus::disconnected;
    last_attempt_s_ = t_now_s;
    ++reconnects_;
    if (!start_connect()) return ReadStatus::disconnected;
  }
  if (state_ == State::connecting) {
    pollfd waiting{socket_, POLLOUT, 0};
    if (poll(&waiting, 1, 0) <= 0) return ReadStatus::disconnected;
    int error = 0;
    socklen_t length = sizeof error;
    if (getsockopt(socket_, SOL_SOCKET, SO_ERROR, &error, &length) != 0 || error != 0) {
      drop_connection();
      return ReadStatus::disconnected;
    }
    state_ = State::connected;
  }

  if (connected_at_s_ < 0.0) connected_at_s_ = t_now_s;
  new_sample_ = false;
  crc_error_this_read_ = false;
  // Messages already received are framed even when the peer has gone since.
  const bool peer_there = receive();
  const bool stream_ok = frame_messages();
  check_name_timeout(t_now_s);

  if (new_sample_) {
    current_.timestamp_s = t_now_s;  // the session clock: device clocks are not ours
  }
  if (!peer_there || !stream_ok) {
    drop_connection();
    last_attempt_s_ = t_now_s;
    return ReadStatus::disconnected;
  }
  if (status_fault_ || crc_error_this_read_ || name_fault_) return ReadStatus::fault;
  if (!new_sample_) return ReadStatus::no_data;
  sample = current_;
  return ReadStatus::ok;
}

void IgtlDevice::write(const ForceCommand& command) {
  if (state_ != State::connected) return;
  if (force_pending_ > 0 && !flush_force()) return;
  if (force_pending_ > 0) {  // the socket has not taken the last one yet: this force is dropped
    ++forces_dropped_;
    return;
  }
  unsigned char* body = force_message_.data() + igtl::kHeaderBytes;
  for (int k = 0; k < 3; ++k) {
    const std::uint64_t bits = std::bit_cast<std::uint64_t>(command.tip_force_D[k]);
    for (int i = 0; i < 8; ++i) body[10 + 8 * k + i] = static_cast<unsigned char>(bits >> (8 * (7 - i)));
  }
  const std::uint64_t crc = igtl::crc64(body, force_message_.size() - igtl::kHeaderBytes);
  for (int i = 0; i < 8; ++i) force_message_[50 + i] = static_cast<unsigned char>(crc >> (8 * (7 - i)));
  force_pending_ = force_message_.size();
  flush_force();
}

bool IgtlDevice::flush_force() {
  const std::size_t at = force_message_.size() - force_pending_;
  const ssize_t sent = ::send(socket_, force_message_.data() + at, force_pending_, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (sent > 0) {
    force_pending_ -= static_cast<std::size_t>(sent);
    forces_sent_ += force_pending_ == 0;
    return true;
  }
  if (sent < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return true;
  drop_connection();  // the peer has gone; read() reports it and reconnects
  return false;
}

}  // namespace lapknot::hw
