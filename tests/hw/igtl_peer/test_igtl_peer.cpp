// lapknot's OpenIGTLink device (hw/src/igtl.cpp) against a peer built on Debian's libopenigtlink
// (1.11, protocol v2), not against lapknot's own encoder (issue 26.2). The peer is a server, as a
// tracker is: two lapknot devices, "Left" and "Right", connect to it, and it sends each connection
// the same stream of both tools -- TRANSFORM, POSITION, TDATA, SENSOR (the jaw) and STATUS, packed by
// the library -- then reads the force each device sends back with the library's parser.
// Every wait is bounded; nothing here can hang.
#include <lapknot/hw/igtl.hpp>

#include <gtest/gtest.h>

#include <igtlClientSocket.h>
#include <igtlMessageHeader.h>
#include <igtlPositionMessage.h>
#include <igtlSensorMessage.h>
#include <igtlServerSocket.h>
#include <igtlStatusMessage.h>
#include <igtlStringMessage.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
#include <igtlUnit.h>
#include <igtl_unit.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <thread>

namespace lapknot::hw {
namespace {

constexpr double kTimeout = 3.0;  // s

double now_s() {
  static const auto start = std::chrono::steady_clock::now();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// A free loopback port: the library's server wants a number, so the kernel picks one first.
int free_port() {
  const int probe = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(probe, reinterpret_cast<sockaddr*>(&address), sizeof address);
  socklen_t length = sizeof address;
  ::getsockname(probe, reinterpret_cast<sockaddr*>(&address), &length);
  ::close(probe);
  return ntohs(address.sin_port);
}

// A tool pose, as the library holds it: rotation R_DT (columns) and the tip in mm.
struct Pose {
  Eigen::Matrix3d R_DT;
  Eigen::Vector3d p_mm;
};

Pose pose_of(double pitch, double yaw, double roll, double depth_m) {
  const Eigen::Vector3d direction = direction_from_pitch_yaw(pitch, yaw);
  return {tool_rotation_D(direction, roll), 1e3 * depth_m * direction};
}

void to_library(const Pose& pose, ::igtl::Matrix4x4& m) {
  ::igtl::IdentityMatrix(m);
  for (int row = 0; row < 3; ++row) {
    for (int column = 0; column < 3; ++column) m[row][column] = static_cast<float>(pose.R_DT(row, column));
    m[row][3] = static_cast<float>(pose.p_mm[row]);
  }
}

// The sample lapknot should make of a pose (float32 on the wire, as the library sends it).
void expect_sample_is(const DeviceSample& sample, const Pose& pose) {
  Eigen::Matrix3d R = pose.R_DT.cast<float>().cast<double>();
  const Eigen::Vector3d direction = (R * kTrocarAxis_D).normalized();
  EXPECT_LT((sample.direction_D - direction).norm(), 1e-6);
  EXPECT_NEAR(sample.insertion_depth_m, 1e-3 * pose.p_mm.cast<float>().cast<double>().dot(direction), 1e-7);
  EXPECT_NEAR(sample.roll_rad, roll_from_rotation_D(R), 1e-5);
  // And the pose itself: the tool's rotation rebuilt from the sample is the library's matrix.
  EXPECT_LT((tool_rotation_D(sample.direction_D, sample.roll_rad) - pose.R_DT).norm(), 1e-5);
}

// The library's messages, packed.
template <class Message>
void pack_and_send(::igtl::ClientSocket::Pointer& socket, typename Message::Pointer& message) {
  message->Pack();
  ASSERT_EQ(socket->Send(message->GetPackPointer(), message->GetPackSize()), 1);
}

class IgtlPeer : public ::testing::Test {
 protected:
  void SetUp() override {
    port_ = free_port();
    server_ = ::igtl::ServerSocket::New();
    ASSERT_EQ(server_->CreateServer(port_), 0) << "port " << port_;
    for (int i = 0; i < 2; ++i) {
      IgtlConfig config;
      config.host = "127.0.0.1";
      config.port = port_;
      config.device_name = i == 0 ? "Left" : "Right";
      config.name_timeout_s = 0.2;
      devices_[i] = std::make_unique<IgtlDevice>(config);
      devices_[i]->open();
      peers_[i] = server_->WaitForConnection(static_cast<unsigned long>(kTimeout * 1000));
      ASSERT_TRUE(peers_[i].IsNotNull()) << "the library's server accepted no connection";
      peers_[i]->SetReceiveTimeout(static_cast<int>(kTimeout * 1000));
    }
  }
  void TearDown() override {
    for (auto& peer : peers_) {
      if (peer.IsNotNull()) peer->CloseSocket();
    }
    server_->CloseSocket();
  }

  // Sends each connection the same message.
  template <class Message>
  void send_to_both(typename Message::Pointer message) {
    for (auto& peer : peers_) pack_and_send<Message>(peer, message);
  }
  void send_transform(const char* name, const Pose& pose) {
    auto message = ::igtl::TransformMessage::New();
    message->SetDeviceName(name);
    ::igtl::Matrix4x4 m;
    to_library(pose, m);
    message->SetMatrix(m);
    send_to_both<::igtl::TransformMessage>(message);
  }

  // Reads device i until it serves a sample (ok), or kTimeout passes.
  ReadStatus read_until(int i, DeviceSample& sample, ReadStatus wanted = ReadStatus::ok) {
    const double deadline = now_s() + kTimeout;
    ReadStatus status = ReadStatus::no_data;
    while (now_s() < deadline) {
      status = devices_[i]->read(now_s(), sample);
      if (status == wanted) return status;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return status;
  }

  int port_ = 0;
  ::igtl::ServerSocket::Pointer server_;
  ::igtl::ClientSocket::Pointer peers_[2];
  std::unique_ptr<IgtlDevice> devices_[2];
};

// A tracker's stream of two tools, interleaved: each device serves its own tool's poses only.
TEST_F(IgtlPeer, TwoToolsOnOneStreamAreChosenByName) {
  DeviceSample samples[2];
  for (int k = 0; k < 20; ++k) {
    const Pose left = pose_of(0.2, -0.1 + 0.01 * k, 0.3, 0.12), right = pose_of(-0.15, 0.25, -0.8 + 0.02 * k, 0.16);
    send_transform("Left", left);
    send_transform("Right", right);
    for (int i = 0; i < 2; ++i) {
      // Both have arrived once a read serves the second of the pair; one read may take both.
      const double deadline = now_s() + kTimeout;
      while (devices_[i]->message_count() < static_cast<std::uint64_t>(2 * (k + 1)) && now_s() < deadline) {
        const ReadStatus status = devices_[i]->read(now_s(), samples[i]);
        ASSERT_NE(status, ReadStatus::fault);
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      SCOPED_TRACE(i == 0 ? "Left" : "Right");
      expect_sample_is(samples[i], i == 0 ? left : right);
    }
  }
  EXPECT_EQ(devices_[0]->names_seen(), (std::vector<std::string>{"Left", "Right"}));
  EXPECT_EQ(devices_[0]->stale_transform_count() + devices_[1]->stale_transform_count(), 0u)
      << "the other tool's transforms are not this tool's stale ones";
}

// POSITION (position and quaternion) and TDATA (the element of the tool's name in a tracker's
// message), packed by the library, give the pose.
TEST_F(IgtlPeer, PositionAndTrackingDataGiveThePose) {
  const Pose left = pose_of(0.1, 0.3, 1.1, 0.14), right = pose_of(-0.3, -0.2, -0.4, 0.09);
  for (int i = 0; i < 2; ++i) {
    const Pose& pose = i == 0 ? left : right;
    auto position = ::igtl::PositionMessage::New();
    position->SetDeviceName(i == 0 ? "Left" : "Right");
    position->SetPackType(::igtl::PositionMessage::ALL);
    position->SetPosition(static_cast<float>(pose.p_mm.x()), static_cast<float>(pose.p_mm.y()),
                          static_cast<float>(pose.p_mm.z()));
    const Eigen::Quaterniond q(pose.R_DT);
    position->SetQuaternion(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()),
                            static_cast<float>(q.w()));
    send_to_both<::igtl::PositionMessage>(position);
  }
  for (int i = 0; i < 2; ++i) {
    DeviceSample sample;
    ASSERT_EQ(read_until(i, sample), ReadStatus::ok);
    SCOPED_TRACE(i == 0 ? "POSITION Left" : "POSITION Right");
    // The quaternion is float32, so the pose is good to about 1e-7 rad less than a matrix.
    EXPECT_LT((tool_rotation_D(sample.direction_D, sample.roll_rad) - (i == 0 ? left : right).R_DT).norm(), 1e-5);
    EXPECT_NEAR(sample.insertion_depth_m, (i == 0 ? left : right).p_mm.norm() * 1e-3, 1e-6);
  }

  const Pose left2 = pose_of(0.05, 0.2, 0.7, 0.15), right2 = pose_of(-0.25, -0.1, -1.2, 0.11);
  auto tdata = ::igtl::TrackingDataMessage::New();
  tdata->SetDeviceName("Tracker");
  for (const auto& [name, pose] : {std::pair{"Right", right2}, std::pair{"Left", left2}}) {
    auto element = ::igtl::TrackingDataElement::New();
    element->SetName(name);
    element->SetType(::igtl::TrackingDataElement::TYPE_6D);
    ::igtl::Matrix4x4 m;
    to_library(pose, m);
    element->SetMatrix(m);
    tdata->AddTrackingDataElement(element);
  }
  send_to_both<::igtl::TrackingDataMessage>(tdata);
  for (int i = 0; i < 2; ++i) {
    DeviceSample sample;
    ASSERT_EQ(read_until(i, sample), ReadStatus::ok);
    SCOPED_TRACE(i == 0 ? "TDATA Left" : "TDATA Right");
    expect_sample_is(sample, i == 0 ? left2 : right2);
  }
  EXPECT_EQ(devices_[1]->names_seen(), (std::vector<std::string>{"Left", "Right", "Tracker"}));
}

// The jaw from a SENSOR of the tool's name; a STATUS from the tracker ("marker occluded") is a fault
// and a message with its text, and its OK clears it.
TEST_F(IgtlPeer, JawFromSensorAndStatusTextAsAMessage) {
  send_transform("Left", pose_of(0.2, 0.1, 0.0, 0.12));
  send_transform("Right", pose_of(-0.2, 0.1, 0.0, 0.12));
  for (int i = 0; i < 2; ++i) {
    auto sensor = ::igtl::SensorMessage::New();
    sensor->SetDeviceName(i == 0 ? "Left" : "Right");
    sensor->SetLength(1);
    sensor->SetValue(0, i == 0 ? 0.625 : 0.125);
    send_to_both<::igtl::SensorMessage>(sensor);
  }
  for (int i = 0; i < 2; ++i) {
    DeviceSample sample;
    const double wanted = i == 0 ? 0.625 : 0.125;
    const double deadline = now_s() + kTimeout;
    while (sample.jaw_opening != wanted && now_s() < deadline) devices_[i]->read(now_s(), sample);
    EXPECT_EQ(sample.jaw_opening, wanted) << "device " << i;
  }

  auto status = ::igtl::StatusMessage::New();
  status->SetDeviceName("Right");
  status->SetCode(::igtl::StatusMessage::STATUS_NOT_FOUND);
  status->SetSubCode(0);
  status->SetErrorName("OCCLUDED");
  status->SetStatusString("marker occluded");
  send_to_both<::igtl::StatusMessage>(status);
  DeviceSample sample;
  ASSERT_EQ(read_until(1, sample, ReadStatus::fault), ReadStatus::fault);
  std::string text;
  ASSERT_TRUE(devices_[1]->take_message(text));
  EXPECT_EQ(text, "igtl: STATUS from 'Right': code 4 (OCCLUDED): marker occluded");
  EXPECT_FALSE(devices_[1]->take_message(text));
  EXPECT_FALSE(devices_[0]->take_message(text)) << "Right's status is not Left's";

  status->SetCode(::igtl::StatusMessage::STATUS_OK);
  status->SetErrorName("OK");
  status->SetStatusString("");
  send_to_both<::igtl::StatusMessage>(status);
  send_transform("Right", pose_of(-0.2, 0.1, 0.0, 0.13));
  ASSERT_EQ(read_until(1, sample), ReadStatus::ok);
  ASSERT_TRUE(devices_[1]->take_message(text));
  EXPECT_EQ(text, "igtl: STATUS from 'Right': OK");
}

// Issue 26.1/26.2: a pure tracker's pedal or switch, through the library's STRING: until a jaw
// opening comes, the grip button is the jaw (pressed closed, released open); "end=1" sets the
// end-of-attempt button, which ends the session (tests/training: Session.AnEndButton...).
TEST_F(IgtlPeer, TheGripButtonIsTheJawAndEndOneIsTheEndButtonOverTheLibrarysString) {
  send_transform("Left", pose_of(0.2, 0.1, 0.0, 0.12));
  auto text = ::igtl::StringMessage::New();
  text->SetDeviceName("Left");
  DeviceSample sample;
  sample.jaw_opening = 0.5;
  const auto send_and_read = [&](const char* content, auto done) {
    text->SetString(content);
    pack_and_send<::igtl::StringMessage>(peers_[0], text);
    const double deadline = now_s() + kTimeout;
    while (!done() && now_s() < deadline) devices_[0]->read(now_s(), sample);
  };
  send_and_read("buttons=1", [&] { return sample.buttons == 1u; });
  EXPECT_EQ(sample.buttons, kGripButton);
  EXPECT_EQ(sample.jaw_opening, 0.0) << "pressed: closed";
  send_and_read("buttons=0", [&] { return sample.buttons == 0u; });
  EXPECT_EQ(sample.jaw_opening, 1.0) << "released: open";
  send_and_read("end=1", [&] { return (sample.buttons & kEndAttemptButton) != 0; });
  EXPECT_EQ(sample.buttons, kEndAttemptButton);
  // A jaw opening from the peer rules from then on: the button is only a button.
  send_and_read("jaw=0.25;buttons=1", [&] { return sample.jaw_opening == 0.25; });
  EXPECT_EQ(sample.jaw_opening, 0.25);
  send_and_read("buttons=0", [&] { return sample.buttons == 0u; });
  EXPECT_EQ(sample.jaw_opening, 0.25);
}

// Each device's write() is a SENSOR the library parses: device name "<tool>-force", three values,
// the tip force in N, unit newton (the library's own packing of it).
TEST_F(IgtlPeer, ForceComesBackAsASensorTheLibraryParses) {
  const Eigen::Vector3d forces[2] = {{1.5, -0.25, 2.0}, {-3.0, 0.125, 0.0625}};
  for (int i = 0; i < 2; ++i) {
    ForceCommand command;
    command.tip_force_D = forces[i];
    devices_[i]->write(command);
  }
  auto newton = ::igtl::Unit::New();
  newton->Init();
  newton->SetPrefix(IGTL_UNIT_PREFIX_NONE);
  newton->Append(IGTL_UNIT_SI_DERIVED_NEWTON, 1);
  for (int i = 0; i < 2; ++i) {
    SCOPED_TRACE(i == 0 ? "Left" : "Right");
    auto header = ::igtl::MessageHeader::New();
    header->InitPack();
    ASSERT_EQ(peers_[i]->Receive(header->GetPackPointer(), header->GetPackSize()), header->GetPackSize());
    header->Unpack();
    EXPECT_STREQ(header->GetDeviceType(), "SENSOR");
    EXPECT_STREQ(header->GetDeviceName(), i == 0 ? "Left-force" : "Right-force");
    auto sensor = ::igtl::SensorMessage::New();
    sensor->SetMessageHeader(header);
    sensor->AllocatePack();
    ASSERT_EQ(peers_[i]->Receive(sensor->GetPackBodyPointer(), sensor->GetPackBodySize()), sensor->GetPackBodySize());
    ASSERT_TRUE(sensor->Unpack(1) & ::igtl::MessageHeader::UNPACK_BODY) << "the library's CRC check failed";
    ASSERT_EQ(sensor->GetLength(), 3u);
    for (unsigned k = 0; k < 3; ++k) EXPECT_EQ(sensor->GetValue(k), forces[i][k]) << "component " << k;
    EXPECT_EQ(sensor->GetUnit(), newton->Pack());
    EXPECT_EQ(sensor->GetUnit(), igtl::kUnitNewton);
  }
}

// lapknot as the server (igtl-listen:), the library's client as the bridge: its TRANSFORM in, the
// force back through its parser.
TEST(IgtlPeerListen, TheLibrarysClientConnectsToLapknot) {
  IgtlConfig config;
  config.listen = true;
  config.host = "127.0.0.1";
  config.port = free_port();
  config.device_name = "Left";
  IgtlDevice device(config);
  auto client = ::igtl::ClientSocket::New();
  std::thread connecting([&] {
    const double deadline = now_s() + kTimeout;
    while (client->ConnectToServer("127.0.0.1", config.port) != 0 && now_s() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  device.open();
  connecting.join();
  client->SetReceiveTimeout(static_cast<int>(kTimeout * 1000));

  const Pose pose = pose_of(0.15, -0.2, 0.4, 0.13);
  auto transform = ::igtl::TransformMessage::New();
  transform->SetDeviceName("Left");
  ::igtl::Matrix4x4 m;
  to_library(pose, m);
  transform->SetMatrix(m);
  pack_and_send<::igtl::TransformMessage>(client, transform);
  DeviceSample sample;
  const double deadline = now_s() + kTimeout;
  ReadStatus status = ReadStatus::no_data;
  while (status != ReadStatus::ok && now_s() < deadline) status = device.read(now_s(), sample);
  ASSERT_EQ(status, ReadStatus::ok);
  expect_sample_is(sample, pose);

  ForceCommand command;
  command.tip_force_D = Eigen::Vector3d(0.5, 0.75, -1.0);
  device.write(command);
  auto header = ::igtl::MessageHeader::New();
  header->InitPack();
  ASSERT_EQ(client->Receive(header->GetPackPointer(), header->GetPackSize()), header->GetPackSize());
  header->Unpack();
  EXPECT_STREQ(header->GetDeviceName(), "Left-force");
  auto sensor = ::igtl::SensorMessage::New();
  sensor->SetMessageHeader(header);
  sensor->AllocatePack();
  ASSERT_EQ(client->Receive(sensor->GetPackBodyPointer(), sensor->GetPackBodySize()), sensor->GetPackBodySize());
  ASSERT_TRUE(sensor->Unpack(1) & ::igtl::MessageHeader::UNPACK_BODY);
  ASSERT_EQ(sensor->GetLength(), 3u);
  for (unsigned k = 0; k < 3; ++k) EXPECT_EQ(sensor->GetValue(k), command.tip_force_D[k]);
  client->CloseSocket();
}

}  // namespace
}  // namespace lapknot::hw
