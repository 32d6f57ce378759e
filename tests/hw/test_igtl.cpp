// OpenIGTLink over loopback against a small server written here: transforms, fragments, CRC
// errors, a dropped connection with reconnect, STATUS faults, the jaw STRING convention.
// Every wait is bounded (kTimeout); nothing here can hang.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/igtl.hpp>

#include <gtest/gtest.h>

#include "allocation_counter.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <thread>

namespace lapknot::hw {
namespace {

constexpr double kTimeout = 3.0;  // s; generous for a loaded CI machine, never reached when passing

double now_s() {
  static const auto start = std::chrono::steady_clock::now();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// A listening socket on 127.0.0.1 with an ephemeral port, and at most one accepted client.
class LoopbackServer {
 public:
  LoopbackServer() {
    listener_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    address.sin_port = 0;
    EXPECT_EQ(::bind(listener_, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
    EXPECT_EQ(::listen(listener_, 4), 0);
    socklen_t length = sizeof address;
    ::getsockname(listener_, reinterpret_cast<sockaddr*>(&address), &length);
    port_ = ntohs(address.sin_port);
  }
  ~LoopbackServer() {
    drop_client();
    ::close(listener_);
  }
  int port() const { return port_; }

  bool accept_client() {
    pollfd waiting{listener_, POLLIN, 0};
    if (poll(&waiting, 1, static_cast<int>(kTimeout * 1000)) <= 0) return false;
    client_ = ::accept(listener_, nullptr, nullptr);
    return client_ >= 0;
  }
  void drop_client() {
    if (client_ >= 0) ::close(client_);
    client_ = -1;
  }
  // Receives exactly `size` bytes, or fewer if kTimeout passes first.
  std::vector<unsigned char> receive(std::size_t size) {
    std::vector<unsigned char> bytes(size);
    std::size_t got = 0;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(kTimeout);
    while (got < size && std::chrono::steady_clock::now() < deadline) {
      pollfd waiting{client_, POLLIN, 10};
      if (poll(&waiting, 1, 10) <= 0) continue;
      const ssize_t n = ::recv(client_, bytes.data() + got, size - got, 0);
      if (n <= 0) break;
      got += static_cast<std::size_t>(n);
    }
    bytes.resize(got);
    return bytes;
  }
  void send(const std::vector<unsigned char>& bytes) {
    std::size_t sent = 0;
    while (sent < bytes.size()) {
      const ssize_t n = ::send(client_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      ASSERT_GT(n, 0);
      sent += static_cast<std::size_t>(n);
    }
  }

 private:
  int listener_ = -1;
  int client_ = -1;
  int port_ = 0;
};

IgtlConfig config_for(const LoopbackServer& server) {
  IgtlConfig config;
  config.host = "127.0.0.1";
  config.port = server.port();
  config.reconnect_interval_s = 0.01;
  return config;
}

// Reads until the status is one of `wanted`, or kTimeout passes. Returns the last status.
ReadStatus read_until(IgtlDevice& device, DeviceSample& sample, std::initializer_list<ReadStatus> wanted) {
  const double deadline = now_s() + kTimeout;
  ReadStatus status = ReadStatus::no_data;
  while (now_s() < deadline) {
    status = device.read(now_s(), sample);
    for (ReadStatus w : wanted) {
      if (status == w) return status;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return status;
}

std::vector<unsigned char> transform_for(double depth_m, double roll, const std::string& name = "Tool") {
  const Eigen::Vector3d direction = direction_from_pitch_yaw(0.2, -0.1);
  return igtl::encode_transform(name, tool_rotation_D(direction, roll), 1e3 * depth_m * direction);
}

std::vector<unsigned char> concat(std::initializer_list<std::vector<unsigned char>> parts) {
  std::vector<unsigned char> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// A device connected to a LoopbackServer that has accepted it.
class IgtlConnected : public ::testing::Test {
 protected:
  void SetUp() override {
    device.open();
    ASSERT_TRUE(server.accept_client());
  }
  LoopbackServer server;
  IgtlDevice device{config_for(server)};
};

// The same, with the tool chosen by name: "Left".
class IgtlNamed : public ::testing::Test {
 protected:
  static IgtlConfig named(const LoopbackServer& server) {
    IgtlConfig config = config_for(server);
    config.device_name = "Left";
    config.name_timeout_s = 0.05;
    return config;
  }
  void SetUp() override {
    device.open();
    ASSERT_TRUE(server.accept_client());
  }
  LoopbackServer server;
  IgtlDevice device{named(server)};
};

std::vector<std::string> messages_of(IgtlDevice& device) {
  std::vector<std::string> out;
  for (std::string text; device.take_message(text);) out.push_back(text);
  return out;
}

TEST(IgtlCrc64, MatchesTheEcma182CheckValues) {
  // CRC-64/ECMA-182 check value (CRC catalogue) and OpenIGTLink's "abc" vector; empty body -> 0.
  EXPECT_EQ(igtl::crc64("123456789", 9), 0x6C40DF5F0B497347ull);
  EXPECT_EQ(igtl::crc64("abc", 3), 0x66501A349A0E0855ull);
  EXPECT_EQ(igtl::crc64(nullptr, 0), 0u);
}

TEST(IgtlMessage, HeaderLayoutIsBigEndianAnd58Bytes) {
  const auto message = igtl::encode_transform("Tool", Eigen::Matrix3d::Identity(), Eigen::Vector3d(1, 2, 3));
  ASSERT_EQ(message.size(), 58u + 48u);
  EXPECT_EQ(message[0], 0);
  EXPECT_EQ(message[1], 1);  // version 1
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(&message[2])), "TRANSFORM");
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(&message[14])), "Tool");
  EXPECT_EQ(message[49], 48);  // body size, low byte last
  // The first float of the body is R(0,0) = 1.0f = 0x3F800000, big-endian.
  EXPECT_EQ(message[58], 0x3F);
  EXPECT_EQ(message[59], 0x80);
}

TEST_F(IgtlConnected, ReadsAStreamOfTransforms) {
  DeviceSample sample;
  EXPECT_EQ(device.read(now_s(), sample), ReadStatus::no_data);
  std::vector<unsigned char> burst;
  for (int i = 1; i <= 20; ++i) {
    const auto m = transform_for(0.1 + 0.001 * i, 0.01 * i);
    burst.insert(burst.end(), m.begin(), m.end());
  }
  server.send(burst);
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  // All 20 may not have arrived in that first read; drain, then the latest one is served.
  const double deadline = now_s() + kTimeout;
  while (device.message_count() < 20 && now_s() < deadline) device.read(now_s(), sample);
  EXPECT_EQ(device.message_count(), 20u);
  // float32 on the wire: 1e-6 relative on 0.12 m (100 um), 1e-5 rad on the roll.
  EXPECT_NEAR(sample.insertion_depth_m, 0.12, 1e-6);
  EXPECT_NEAR(sample.roll_rad, 0.20, 1e-5);
  EXPECT_LT((sample.direction_D - direction_from_pitch_yaw(0.2, -0.1)).norm(), 1e-6);
  EXPECT_NEAR(sample.direction_D.norm(), 1.0, 1e-12);
}

TEST_F(IgtlConnected, ReassemblesMessagesSplitAcrossReads) {
  const auto message = transform_for(0.15, -0.4);
  DeviceSample sample;
  ReadStatus status = ReadStatus::no_data;
  for (std::size_t at = 0; at < message.size(); at += 7) {
    const std::size_t end = std::min(message.size(), at + 7);
    server.send(std::vector<unsigned char>(message.begin() + at, message.begin() + end));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    status = device.read(now_s(), sample);
    if (end < message.size()) {
      ASSERT_EQ(status, ReadStatus::no_data) << "served a partial message at " << end;
    }
  }
  if (status != ReadStatus::ok) {
    ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  }
  EXPECT_NEAR(sample.insertion_depth_m, 0.15, 1e-6);
  EXPECT_NEAR(sample.roll_rad, -0.4, 1e-5);
}

TEST_F(IgtlConnected, RejectsAMessageWithABadCrc) {
  DeviceSample sample;
  server.send(transform_for(0.11, 0.0));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  auto corrupt = transform_for(0.25, 0.0);
  corrupt[58 + 40] ^= 0x01;  // one bit of the translation
  server.send(corrupt);
  EXPECT_EQ(read_until(device, sample, {ReadStatus::fault}), ReadStatus::fault);
  EXPECT_EQ(device.crc_error_count(), 1u);
  EXPECT_NEAR(sample.insertion_depth_m, 0.11, 1e-6);  // the corrupt pose was not served
  server.send(transform_for(0.13, 0.0));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  EXPECT_NEAR(sample.insertion_depth_m, 0.13, 1e-6);
}

TEST_F(IgtlConnected, DroppedConnectionIsReportedAndReconnected) {
  DeviceSample sample;
  server.send(transform_for(0.12, 0.0));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  server.send(transform_for(0.125, 0.0));
  server.drop_client();  // mid-stream
  EXPECT_EQ(read_until(device, sample, {ReadStatus::disconnected}), ReadStatus::disconnected);
  EXPECT_FALSE(device.connected());
  // The device retries on its own; the server takes the new connection and streams again.
  const double deadline = now_s() + kTimeout;
  while (!device.connected() && now_s() < deadline) {
    device.read(now_s(), sample);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(device.connected());
  EXPECT_GE(device.reconnect_count(), 1u);
  ASSERT_TRUE(server.accept_client());
  server.send(transform_for(0.14, 0.0));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  EXPECT_NEAR(sample.insertion_depth_m, 0.14, 1e-6);
}

TEST_F(IgtlConnected, StatusErrorLatchesAFaultUntilStatusOk) {
  DeviceSample sample;
  server.send(igtl::encode_status("Tool", 8, "motor overheat"));
  EXPECT_EQ(read_until(device, sample, {ReadStatus::fault}), ReadStatus::fault);
  EXPECT_EQ(device.last_status_message(), "motor overheat");
  server.send(transform_for(0.12, 0.0));  // transforms during the fault do not clear it
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(device.read(now_s(), sample), ReadStatus::fault);
  server.send(concat({igtl::encode_status("Tool", 1, ""), transform_for(0.16, 0.0)}));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  EXPECT_NEAR(sample.insertion_depth_m, 0.16, 1e-6);
}

TEST_F(IgtlConnected, JawAndButtonsComeFromAStringMessage) {
  DeviceSample sample;
  server.send(concat({transform_for(0.12, 0.0), igtl::encode_string("Tool", "jaw=0.25;buttons=5")}));
  const double deadline = now_s() + kTimeout;
  while ((sample.buttons != 5u) && now_s() < deadline) device.read(now_s(), sample);
  EXPECT_EQ(sample.buttons, 5u);
  EXPECT_EQ(sample.jaw_opening, 0.25);
}

TEST_F(IgtlConnected, ReadingDoesNotAllocate) {
  // Messages are encoded before counting; the server's send() does not allocate.
  std::vector<std::vector<unsigned char>> messages;
  for (int i = 0; i < 200; ++i) {
    messages.push_back(transform_for(0.1 + 1e-4 * i, 0.001 * i));
    messages.push_back(igtl::encode_string("Tool", "jaw=0.5;buttons=1"));
  }
  messages.push_back(igtl::encode_status("Tool", 2, "test fault"));
  DeviceSample sample;
  int ok = 0, fault = 0;
  test::count_allocations(true);
  for (const auto& m : messages) {
    server.send(m);
    const ReadStatus status = device.read(now_s(), sample);
    ok += status == ReadStatus::ok;
    fault += status == ReadStatus::fault;
  }
  fault += read_until(device, sample, {ReadStatus::fault}) == ReadStatus::fault;
  test::count_allocations(false);
  EXPECT_EQ(test::allocation_count(), 0);
  EXPECT_GT(ok, 0);  // the control: reads really parsed messages
  EXPECT_GE(fault, 1);
}

TEST_F(IgtlConnected, GarbageDropsTheConnectionInsteadOfStallingIt) {
  DeviceSample sample;
  server.send(transform_for(0.12, 0.0));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  // A header claiming version 1 and a 2^60-byte body: no real message is that big.
  auto bogus = igtl::encode_message("IMAGE", "Tool", {});
  bogus[42] = 0x10;
  server.send(bogus);
  EXPECT_EQ(read_until(device, sample, {ReadStatus::disconnected}), ReadStatus::disconnected);
  EXPECT_NEAR(sample.insertion_depth_m, 0.12, 1e-6);  // nothing was served from the garbage
}

// Issue 28.11: a peer floods transforms (a thread sends 20,000, 2.1 MB, as fast as loopback takes
// them). Each read() receives at most one buffer's worth and decodes one transform, the newest it
// has; the older ones are counted as stale. Before, one read() parsed every message of up to 1 MiB.
TEST_F(IgtlConnected, AFloodIsReadInBoundedStepsAndTheNewestTransformWins) {
  constexpr int kMessages = 20000;
  const auto depth_of = [](int i) { return 0.05 + 1e-5 * i; };  // the depth names the message
  std::vector<unsigned char> flood;
  for (int i = 0; i < kMessages; ++i) {
    const auto m = transform_for(depth_of(i), 0.0);
    flood.insert(flood.end(), m.begin(), m.end());
  }
  std::thread sender([&] { server.send(flood); });
  DeviceSample sample;
  int reads = 0, served = 0;
  const double deadline = now_s() + kTimeout;
  while (device.message_count() < static_cast<std::uint64_t>(kMessages) && now_s() < deadline) {
    const ReadStatus status = device.read(now_s(), sample);
    ++reads;
    const auto& work = device.last_read_work();
    ASSERT_LE(work.bytes_received, igtl::kMaxBytesPerRead);
    ASSERT_LE(work.messages_decoded, 1) << "only the newest transform of a read is decoded";
    if (status == ReadStatus::ok) {
      ++served;
      // The newest message framed so far is the one served.
      ASSERT_NEAR(sample.insertion_depth_m, depth_of(static_cast<int>(device.message_count()) - 1), 2e-6);
    } else {
      ASSERT_EQ(status, ReadStatus::no_data);
    }
  }
  sender.join();
  ASSERT_EQ(device.message_count(), static_cast<std::uint64_t>(kMessages));
  EXPECT_NEAR(sample.insertion_depth_m, depth_of(kMessages - 1), 2e-6);
  EXPECT_EQ(device.stale_transform_count(), static_cast<std::uint64_t>(kMessages - served));
  EXPECT_GE(reads, static_cast<int>(flood.size() / igtl::kMaxBytesPerRead)) << "more than a buffer per read";
  EXPECT_EQ(device.crc_error_count(), 0u);
}

// STRING and STATUS are decoded in order within the budget; past it they wait for the next read(),
// so the last jaw opening and a fault at the end of a flood of them are not lost.
TEST_F(IgtlConnected, AFloodOfStringsIsDecodedWithinTheBudgetAndAFaultAtItsEndIsKept) {
  std::vector<unsigned char> flood = transform_for(0.12, 0.0);
  constexpr int kStrings = 2000;
  for (int i = 1; i <= kStrings; ++i) {
    const auto m = igtl::encode_string("Tool", "jaw=" + std::to_string(i / double(kStrings)) + ";buttons=" + std::to_string(i));
    flood.insert(flood.end(), m.begin(), m.end());
  }
  const auto fault = igtl::encode_status("Tool", 8, "flooded");
  flood.insert(flood.end(), fault.begin(), fault.end());
  std::thread sender([&] { server.send(flood); });
  DeviceSample sample;
  ReadStatus status = ReadStatus::no_data;
  int reads = 0;
  const double deadline = now_s() + kTimeout;
  while (status != ReadStatus::fault && now_s() < deadline) {
    status = device.read(now_s(), sample);
    ++reads;
    ASSERT_LE(device.last_read_work().messages_decoded, igtl::kMaxDecodedPerRead);
    ASSERT_LE(device.last_read_work().bytes_received, igtl::kMaxBytesPerRead);
  }
  sender.join();
  ASSERT_EQ(status, ReadStatus::fault);
  EXPECT_EQ(device.last_status_message(), "flooded");
  EXPECT_EQ(device.message_count(), static_cast<std::uint64_t>(kStrings + 2));
  EXPECT_GE(reads, (kStrings + 2) / igtl::kMaxDecodedPerRead) << "the budget held";
  server.send(concat({igtl::encode_status("Tool", 1, ""), transform_for(0.13, 0.0)}));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  EXPECT_EQ(sample.buttons, static_cast<std::uint32_t>(kStrings)) << "every string was applied, in order";
  EXPECT_EQ(sample.jaw_opening, 1.0);
}

TEST(IgtlDevice, FiltersByDeviceNameAndSkipsOtherTypesAndVersion2Headers) {
  LoopbackServer server;
  IgtlConfig config = config_for(server);
  config.device_name = "Left";
  IgtlDevice device(config);
  device.open();
  ASSERT_TRUE(server.accept_client());
  // A large IMAGE (skipped without buffering it), a transform for another tool, then a protocol v3
  // (header version 2) transform for ours, with its 12-byte extended header.
  const std::vector<unsigned char> image(200000, 0xAB);
  const auto plain = transform_for(0.17, 0.3, "Left");
  std::vector<unsigned char> v2_body(12 + 48, 0);
  v2_body[1] = 12;  // extended header size, big-endian u16; no metadata
  std::copy(plain.begin() + 58, plain.end(), v2_body.begin() + 12);
  // 200 kB can exceed the loopback socket buffers, so a thread sends while the device reads.
  std::thread sender([&] {
    server.send(concat({igtl::encode_message("IMAGE", "Left", image), transform_for(0.05, 0.0, "Right"),
                        igtl::encode_message("TRANSFORM", "Left", v2_body, 0, 2)}));
  });
  DeviceSample sample;
  const ReadStatus status = read_until(device, sample, {ReadStatus::ok});
  sender.join();
  ASSERT_EQ(status, ReadStatus::ok);
  EXPECT_NEAR(sample.insertion_depth_m, 0.17, 1e-6);
  EXPECT_NEAR(sample.roll_rad, 0.3, 1e-5);
}

// Issue 26: a tracker sends two tools on one connection. With #Left the Right tool's transforms are
// skipped: every sample served is Left's, so nothing reads as a jump between the two.
TEST_F(IgtlNamed, TwoToolsInterleavedOnOneConnectionServeOnlyTheChosenOne) {
  DeviceSample sample;
  int served = 0;
  for (int i = 0; i < 50; ++i) {
    server.send(concat({transform_for(0.10 + 1e-4 * i, 0.0, "Left"), transform_for(0.20, 1.0, "Right")}));
    std::this_thread::sleep_for(std::chrono::microseconds(300));
    const ReadStatus status = device.read(now_s(), sample);
    ASSERT_NE(status, ReadStatus::fault);
    if (status == ReadStatus::ok) {
      ++served;
      ASSERT_NEAR(sample.insertion_depth_m, 0.10 + 1e-4 * i, 1e-4) << "a Right transform was served at " << i;
      ASSERT_NEAR(sample.roll_rad, 0.0, 1e-5);
    }
  }
  EXPECT_GT(served, 0);
  EXPECT_EQ(device.names_seen(), (std::vector<std::string>{"Left", "Right"}));
  EXPECT_EQ(device.followed_name(), "Left");
}

// Without a name the first tool that sends a pose is followed, and the other is announced.
TEST_F(IgtlConnected, WithoutANameTheFirstToolIsFollowedAndTheOtherAnnounced) {
  DeviceSample sample;
  server.send(transform_for(0.11, 0.0, "Left"));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  server.send(concat({transform_for(0.25, 0.5, "Right"), transform_for(0.12, 0.0, "Left")}));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  EXPECT_NEAR(sample.insertion_depth_m, 0.12, 1e-6);
  server.send(transform_for(0.26, 0.5, "Right"));
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(device.read(now_s(), sample), ReadStatus::no_data);
  EXPECT_EQ(device.followed_name(), "Left");
  const auto messages = messages_of(device);
  ASSERT_EQ(messages.size(), 2u);
  EXPECT_NE(messages[0].find("following device 'Left'"), std::string::npos) << messages[0];
  EXPECT_NE(messages[1].find("ignoring device 'Right'"), std::string::npos) << messages[1];
}

// A wrong name: only other tools' poses arrive. After name_timeout_s read() returns fault and one
// message lists the names seen; the chosen tool's first pose clears it.
TEST_F(IgtlNamed, ANameNobodySendsIsAFaultThatListsTheNamesSeen) {
  DeviceSample sample;
  const double start = now_s();
  ReadStatus status = ReadStatus::no_data;
  while (status != ReadStatus::fault && now_s() < start + kTimeout) {
    server.send(concat({transform_for(0.2, 0.0, "Right"), igtl::encode_tdata("Tracker", {{"Probe", {}, {}, 2}})}));
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    status = device.read(now_s(), sample);
    if (now_s() < start + 0.04) {
      ASSERT_NE(status, ReadStatus::fault) << "before the timeout";
    }
  }
  ASSERT_EQ(status, ReadStatus::fault);
  EXPECT_GE(now_s() - start, 0.05);
  const auto messages = messages_of(device);
  ASSERT_EQ(messages.size(), 1u);
  EXPECT_NE(messages[0].find("no pose from device 'Left' within 0.05 s"), std::string::npos) << messages[0];
  EXPECT_NE(messages[0].find("'Right', 'Tracker', 'Probe'"), std::string::npos) << messages[0];
  server.send(transform_for(0.13, 0.0, "Left"));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  EXPECT_NEAR(sample.insertion_depth_m, 0.13, 1e-6);
  EXPECT_TRUE(messages_of(device).empty()) << "the fault is announced once";
}

// POSITION with 4, 3 and no quaternion values, and TDATA (the named element, or the first of a
// message of that name) give the same sample as the TRANSFORM of that pose.
TEST_F(IgtlNamed, PositionAndTrackingDataGiveTheTransformsPose) {
  const Eigen::Vector3d direction = direction_from_pitch_yaw(0.2, -0.1);
  const Eigen::Matrix3d R = tool_rotation_D(direction, -0.7);
  const Eigen::Vector3d p_mm = 140.0 * direction;
  DeviceSample expected, sample;
  server.send(igtl::encode_transform("Left", R, p_mm));
  ASSERT_EQ(read_until(device, expected, {ReadStatus::ok}), ReadStatus::ok);
  const auto same_pose = [&](const DeviceSample& s, bool with_roll) {
    EXPECT_NEAR(s.insertion_depth_m, expected.insertion_depth_m, 1e-6);
    EXPECT_LT((s.direction_D - expected.direction_D).norm(), 1e-6);
    if (with_roll) {
      EXPECT_NEAR(s.roll_rad, expected.roll_rad, 1e-5);
    }
  };
  const Eigen::Quaterniond q(R);
  for (int values : {4, 3}) {
    for (const Eigen::Quaterniond& sign : {q, Eigen::Quaterniond(-q.coeffs())}) {
      sample = {};
      server.send(igtl::encode_position("Left", sign, p_mm, values));
      ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
      SCOPED_TRACE("POSITION with " + std::to_string(values) + " quaternion values");
      same_pose(sample, true);
    }
  }
  sample.roll_rad = 0.3;  // a position alone keeps the roll
  server.send(igtl::encode_position("Left", q, p_mm, 0));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  same_pose(sample, false);
  EXPECT_NEAR(sample.roll_rad, expected.roll_rad, 1e-5) << "the device's last roll, not the argument's";

  const igtl::TrackingElement left{"Left", R, p_mm, 2}, other{"Right", Eigen::Matrix3d::Identity(), {0, 0, -50}, 2};
  server.send(igtl::encode_tdata("Tracker", {other, left}));
  sample = {};
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  same_pose(sample, true);
  server.send(igtl::encode_tdata("Tracker", {other}));  // no Left in it
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(device.read(now_s(), sample), ReadStatus::no_data);
  server.send(igtl::encode_tdata("Left", {{"Tip", R, p_mm, 2}, other}));  // the message's name: its first element
  sample = {};
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  same_pose(sample, true);
}

TEST_F(IgtlNamed, JawFromTheFirstValueOfASensorMessage) {
  DeviceSample sample;
  server.send(concat({transform_for(0.12, 0.0, "Left"), igtl::encode_sensor("Left", {0.375, 9.0}),
                      igtl::encode_sensor("Right", {0.9})}));
  const double deadline = now_s() + kTimeout;
  while (sample.jaw_opening != 0.375 && now_s() < deadline) device.read(now_s(), sample);
  EXPECT_EQ(sample.jaw_opening, 0.375);
  server.send(concat({igtl::encode_sensor("Left", {1.7}), transform_for(0.12, 0.0, "Left")}));
  while (sample.jaw_opening != 1.0 && now_s() < deadline) device.read(now_s(), sample);
  EXPECT_EQ(sample.jaw_opening, 1.0) << "clamped to [0, 1]";
}

// A tracker's STATUS ("marker occluded") is a message for the session, once per change.
TEST_F(IgtlNamed, StatusTextIsAMessage) {
  DeviceSample sample;
  server.send(concat({transform_for(0.12, 0.0, "Left"), igtl::encode_status("Left", 13, "marker occluded"),
                      igtl::encode_status("Left", 13, "marker occluded"), igtl::encode_status("Right", 13, "not ours")}));
  EXPECT_EQ(read_until(device, sample, {ReadStatus::fault}), ReadStatus::fault);
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  device.read(now_s(), sample);
  server.send(igtl::encode_status("Left", 1, ""));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::no_data}), ReadStatus::no_data);
  EXPECT_EQ(messages_of(device), (std::vector<std::string>{"igtl: STATUS from 'Left': code 13 (ERROR): marker occluded",
                                                           "igtl: STATUS from 'Left': OK"}));
}

// write() sends a SENSOR "Left-force": three float64, the tip force in N, unit newton.
TEST_F(IgtlNamed, WriteSendsTheForceAsASensorMessage) {
  EXPECT_EQ(device.force_name(), "Left-force");
  ForceCommand command;
  command.tip_force_D = Eigen::Vector3d(1.25, -0.5, 3e-3);
  device.write(command);
  command.tip_force_D = Eigen::Vector3d(0.0, 2.0, -4.0);
  device.write(command);
  const auto bytes = server.receive(2 * (58 + 10 + 24));
  ASSERT_EQ(bytes.size(), 2u * (58 + 10 + 24));
  std::size_t used = 0;
  igtl::DecodedMessage message;
  ASSERT_TRUE(igtl::decode_message(bytes, message, &used));
  EXPECT_EQ(message.type, "SENSOR");
  EXPECT_EQ(message.device_name, "Left-force");
  EXPECT_TRUE(message.crc_ok);
  std::uint64_t unit = 0;
  std::vector<double> values;
  ASSERT_TRUE(igtl::decode_sensor(message.body, unit, values));
  EXPECT_EQ(unit, igtl::kUnitNewton);
  EXPECT_EQ(values, (std::vector<double>{1.25, -0.5, 3e-3}));
  ASSERT_TRUE(igtl::decode_message({bytes.begin() + static_cast<long>(used), bytes.end()}, message));
  EXPECT_TRUE(message.crc_ok);
  ASSERT_TRUE(igtl::decode_sensor(message.body, unit, values));
  EXPECT_EQ(values, (std::vector<double>{0.0, 2.0, -4.0}));
  EXPECT_EQ(device.forces_sent(), 2u);
}

TEST_F(IgtlNamed, WritingDoesNotAllocate) {
  ForceCommand command;
  test::count_allocations(true);
  for (int i = 0; i < 100; ++i) {
    command.tip_force_D.x() = 0.01 * i;
    device.write(command);
  }
  test::count_allocations(false);
  EXPECT_EQ(test::allocation_count(), 0);
  EXPECT_EQ(server.receive(100 * 92).size(), 100u * 92u);
}

// A client socket for the server-mode tests: connects (retrying for kTimeout) and sends.
class LoopbackClient {
 public:
  explicit LoopbackClient(int port) {
    const double deadline = now_s() + kTimeout;
    while (now_s() < deadline) {
      socket_ = ::socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in address{};
      address.sin_family = AF_INET;
      address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      address.sin_port = htons(static_cast<std::uint16_t>(port));
      if (::connect(socket_, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0) return;
      ::close(socket_);
      socket_ = -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  ~LoopbackClient() {
    if (socket_ >= 0) ::close(socket_);
  }
  bool connected() const { return socket_ >= 0; }
  void send(const std::vector<unsigned char>& bytes) {
    ASSERT_EQ(::send(socket_, bytes.data(), bytes.size(), MSG_NOSIGNAL), static_cast<ssize_t>(bytes.size()));
  }

 private:
  int socket_ = -1;
};

int free_port() {
  LoopbackServer probe;  // take an ephemeral port, then free it
  return probe.port();
}

// Server mode (igtl-listen:): open() waits for a peer, reads it, and takes the next one when it goes.
TEST(IgtlListen, ServesThePeerThatConnectsAndTheNextOneWhenItGoes) {
  IgtlConfig config;
  config.listen = true;
  config.port = free_port();
  config.device_name = "Left";
  IgtlDevice device(config);
  std::unique_ptr<LoopbackClient> client;
  std::thread connecting([&] { client = std::make_unique<LoopbackClient>(config.port); });
  device.open();
  connecting.join();
  ASSERT_TRUE(client->connected());
  DeviceSample sample;
  client->send(concat({transform_for(0.2, 0.0, "Right"), transform_for(0.14, 0.1, "Left")}));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  EXPECT_NEAR(sample.insertion_depth_m, 0.14, 1e-6);
  client.reset();  // the peer goes
  EXPECT_EQ(read_until(device, sample, {ReadStatus::disconnected}), ReadStatus::disconnected);
  LoopbackClient next(config.port);
  ASSERT_TRUE(next.connected());
  next.send(transform_for(0.16, 0.0, "Left"));
  ASSERT_EQ(read_until(device, sample, {ReadStatus::ok}), ReadStatus::ok);
  EXPECT_NEAR(sample.insertion_depth_m, 0.16, 1e-6);
  EXPECT_EQ(device.reconnect_count(), 1u);
}

TEST(IgtlListen, OpenFailsClearlyWhenNoPeerConnects) {
  IgtlConfig config;
  config.listen = true;
  config.port = free_port();
  config.connect_timeout_s = 0.05;
  IgtlDevice device(config);
  try {
    device.open();
    FAIL() << "opened without a peer";
  } catch (const InputError& error) {
    EXPECT_EQ(error.source(), "igtl-listen:127.0.0.1:" + std::to_string(config.port));
    EXPECT_EQ(error.field(), "listen");
    EXPECT_NE(std::string(error.what()).find("no peer connected within 0.05 s"), std::string::npos) << error.what();
  }
}

TEST(IgtlDevice, OpenFailsClearlyWhenNobodyListens) {
  int port = 0;
  {
    LoopbackServer closed;  // take an ephemeral port, then free it
    port = closed.port();
  }
  IgtlConfig config;
  config.port = port;
  config.connect_timeout_s = 0.5;
  IgtlDevice device(config);
  try {
    device.open();
    FAIL() << "connected to a closed port";
  } catch (const InputError& error) {
    EXPECT_EQ(error.source(), "igtl:127.0.0.1:" + std::to_string(port));
    EXPECT_EQ(error.field(), "connect");
  }
}

}  // namespace
}  // namespace lapknot::hw
