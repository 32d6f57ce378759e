// Recording format: round trip, a cut at every byte, a flipped byte anywhere, wrong magic/version.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/recording.hpp>

#include <gtest/gtest.h>

#include "allocation_counter.hpp"
#include "full_disk.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace lapknot::hw {
namespace {

namespace fs = std::filesystem;

std::string temp_path(const std::string& name) {
  return (fs::temp_directory_path() / ("lapknot_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::vector<char>& bytes, std::size_t count) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(count));
}

RecordingHeader two_instrument_header() {
  RecordingHeader header;
  header.scene_hash = 0x0123456789ABCDEFull;
  header.program_version = "lapknot 0.1.0-test";
  header.tick_rate_hz = 1000.0;
  header.start_time_unix_s = 1765500000.25;
  DeviceLimits tracker;
  tracker.max_force_norm_N = 0.0;
  tracker.max_tip_speed_m_per_s = 1.25;
  header.instruments = {{"left", "scripted", DeviceLimits{}}, {"right", "igtl", tracker}};
  return header;
}

DeviceSample sample_for(std::uint64_t tick, int instrument) {
  DeviceSample s;
  s.timestamp_s = tick * 1e-3;
  s.direction_D = Eigen::Vector3d(0.1 * std::sin(tick * 0.1 + instrument), 0.05, -1.0).normalized();
  s.insertion_depth_m = 0.1 + 1e-4 * tick;
  s.roll_rad = -0.3 * instrument + 1e-3 * tick;
  s.jaw_opening = (tick % 10) / 10.0;
  s.buttons = static_cast<std::uint32_t>(tick * 7 + instrument);
  return s;
}

ForceCommand force_for(std::uint64_t tick, int instrument) {
  ForceCommand f;
  f.tip_force_D = Eigen::Vector3d(0.1 * tick, -0.2 * instrument, 1.0 / (tick + 1.0));
  f.roll_torque_Nm = 1e-3 * tick;
  return f;
}

// For tests of the writer rather than the data: a writer of two_instrument_header() flushing every
// `every` records, and a tick of two instruments at rest.
RecordingWriter flushing_writer(const std::string& path, std::size_t every) {
  RecordingWriterConfig config;
  config.flush_every_records = every;
  return RecordingWriter(path, two_instrument_header(), config);
}
struct BlankTick {
  DeviceSample samples[2];
  ReadStatus statuses[2] = {ReadStatus::ok, ReadStatus::ok};
  ForceCommand forces[2];
  void write(RecordingWriter& writer, std::uint64_t tick) const { writer.write_tick(tick, samples, statuses, forces); }
};

// Writes ticks [0, ticks) with events after ticks 0 and 2, flushing after every record so that
// the file size after each record is known: those are the record boundaries.
std::vector<std::uintmax_t> write_small_recording(const std::string& path, std::uint64_t ticks) {
  std::vector<std::uintmax_t> boundaries;
  RecordingWriter writer(path, two_instrument_header());
  boundaries.push_back(fs::file_size(path));  // preamble + header
  for (std::uint64_t tick = 0; tick < ticks; ++tick) {
    const DeviceSample samples[2] = {sample_for(tick, 0), sample_for(tick, 1)};
    const ReadStatus statuses[2] = {ReadStatus::ok, tick == 1 ? ReadStatus::disconnected : ReadStatus::no_data};
    const ForceCommand forces[2] = {force_for(tick, 0), force_for(tick, 1)};
    writer.write_tick(tick, samples, statuses, forces);
    writer.flush();
    boundaries.push_back(fs::file_size(path));
    if (tick == 0 || tick == 2) {
      writer.write_event({tick, tick == 0 ? EventKind::grasp : EventKind::fault, static_cast<std::uint8_t>(tick == 0 ? 0 : 1),
                          static_cast<std::uint32_t>(17 + tick), tick == 0 ? "needle" : "jump"});
      writer.flush();
      boundaries.push_back(fs::file_size(path));
    }
  }
  writer.close();
  boundaries.push_back(fs::file_size(path));
  return boundaries;
}

bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

TEST(Crc32, MatchesTheStandardCheckValue) {
  // The CRC-32 check value of "123456789" from the CRC catalogue.
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32("", 0), 0u);
  // Running CRC over two pieces equals the CRC of the whole.
  EXPECT_EQ(crc32("6789", 4, crc32("12345", 5)), 0xCBF43926u);
}

TEST(Recording, RoundTripKeepsEveryBit) {
  const std::string path = temp_path("roundtrip.lkrec");
  {
    RecordingWriterConfig config;
    config.flush_every_records = 7;
    RecordingWriter writer(path, two_instrument_header(), config);
    for (std::uint64_t tick = 0; tick < 500; ++tick) {
      DeviceSample samples[2] = {sample_for(tick, 0), sample_for(tick, 1)};
      if (tick == 250) samples[1].insertion_depth_m = std::numeric_limits<double>::quiet_NaN();  // raw, as read
      const ReadStatus statuses[2] = {ReadStatus::ok, static_cast<ReadStatus>(tick % 5)};
      const ForceCommand forces[2] = {force_for(tick, 0), force_for(tick, 1)};
      writer.write_tick(tick, samples, statuses, forces);
      if (tick % 100 == 0) writer.write_event({tick, EventKind::puncture, kNoInstrument, 3, std::string(300, 'x')});
    }
  }  // the destructor closes
  const Recording r = read_recording(path);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.header.scene_hash, 0x0123456789ABCDEFull);
  EXPECT_EQ(r.header.program_version, "lapknot 0.1.0-test");
  EXPECT_EQ(r.header.tick_rate_hz, 1000.0);
  EXPECT_EQ(r.header.start_time_unix_s, 1765500000.25);
  ASSERT_EQ(r.header.instruments.size(), 2u);
  EXPECT_EQ(r.header.instruments[1].name, "right");
  EXPECT_EQ(r.header.instruments[1].kind, "igtl");
  EXPECT_EQ(r.header.instruments[1].limits.max_force_norm_N, 0.0);
  EXPECT_EQ(r.header.instruments[1].limits.max_tip_speed_m_per_s, 1.25);
  EXPECT_EQ(r.header.instruments[0].limits.max_insertion_m, DeviceLimits{}.max_insertion_m);
  ASSERT_EQ(r.ticks.size(), 500u);
  for (std::uint64_t tick = 0; tick < 500; ++tick) {
    ASSERT_EQ(r.ticks[tick], tick);
    for (int i = 0; i < 2; ++i) {
      DeviceSample expected = sample_for(tick, i);
      if (tick == 250 && i == 1) expected.insertion_depth_m = std::numeric_limits<double>::quiet_NaN();
      const DeviceSample& got = r.samples[i][tick].sample;
      ASSERT_TRUE(same_bits(got.timestamp_s, expected.timestamp_s));
      for (int k = 0; k < 3; ++k) ASSERT_TRUE(same_bits(got.direction_D[k], expected.direction_D[k]));
      ASSERT_TRUE(same_bits(got.insertion_depth_m, expected.insertion_depth_m)) << tick;
      ASSERT_TRUE(same_bits(got.roll_rad, expected.roll_rad));
      ASSERT_TRUE(same_bits(got.jaw_opening, expected.jaw_opening));
      ASSERT_EQ(got.buttons, expected.buttons);
      ASSERT_EQ(r.samples[i][tick].status, i == 0 ? ReadStatus::ok : static_cast<ReadStatus>(tick % 5));
      const ForceCommand f = force_for(tick, i);
      for (int k = 0; k < 3; ++k) ASSERT_TRUE(same_bits(r.forces[i][tick].tip_force_D[k], f.tip_force_D[k]));
      ASSERT_TRUE(same_bits(r.forces[i][tick].roll_torque_Nm, f.roll_torque_Nm));
    }
  }
  ASSERT_EQ(r.events.size(), 5u);
  EXPECT_EQ(r.events[3].tick, 300u);
  EXPECT_EQ(r.events[3].kind, EventKind::puncture);
  EXPECT_EQ(r.events[3].instrument, kNoInstrument);
  EXPECT_EQ(r.events[3].code, 3u);
  EXPECT_EQ(r.events[3].text, std::string(kMaxEventText, 'x'));  // cut to the limit
  EXPECT_EQ(r.valid_bytes, fs::file_size(path));
  fs::remove(path);
}

TEST(Recording, ACutAtEveryByteIsReadUpToTheLastCompleteRecord) {
  const std::string path = temp_path("cut_source.lkrec");
  const std::string cut_path = temp_path("cut.lkrec");
  const std::vector<std::uintmax_t> boundaries = write_small_recording(path, 4);
  const std::vector<char> bytes = read_bytes(path);
  ASSERT_EQ(bytes.size(), boundaries.back());
  const Recording full = read_recording(path);
  // The file itself is read once (read_recording); the cuts go through the same parser in memory.
  const std::vector<unsigned char> data(bytes.begin(), bytes.end());
  for (std::size_t cut = 0; cut <= bytes.size(); ++cut) {
    const std::span<const unsigned char> prefix(data.data(), cut);
    if (cut < boundaries.front()) {
      EXPECT_THROW(parse_recording(prefix, "cut"), InputError) << "cut " << cut << " inside the header";
      continue;
    }
    Recording r;
    ASSERT_NO_THROW(r = parse_recording(prefix, "cut")) << "cut at byte " << cut;
    // The last boundary at or below the cut is where reading must stop.
    std::size_t complete = 0;
    while (complete + 1 < boundaries.size() && boundaries[complete + 1] <= cut) ++complete;
    EXPECT_EQ(r.valid_bytes, boundaries[complete]) << "cut " << cut;
    EXPECT_EQ(r.truncated, cut != bytes.size()) << "cut " << cut;
    ASSERT_LE(r.ticks.size(), full.ticks.size());
    const std::size_t events_expected = (complete >= 2 ? 1 : 0) + (complete >= 5 ? 1 : 0);  // records 2 and 5
    const std::size_t ticks_expected = complete - events_expected - (cut == bytes.size() ? 1 : 0);
    EXPECT_EQ(r.ticks.size(), ticks_expected) << "cut " << cut;
    EXPECT_EQ(r.events.size(), events_expected) << "cut " << cut;
    for (std::size_t i = 0; i < r.ticks.size(); ++i) {
      EXPECT_EQ(r.samples[1][i].sample.buttons, full.samples[1][i].sample.buttons);
    }
  }
  write_bytes(cut_path, bytes, bytes.size() / 2);  // and one real truncated file
  EXPECT_TRUE(read_recording(cut_path).truncated);
  fs::remove(path);
  fs::remove(cut_path);
}

TEST(Recording, AFlippedByteAnywhereIsReportedWithItsOffset) {
  const std::string path = temp_path("flip_source.lkrec");
  const std::string bad_path = temp_path("flip.lkrec");
  const std::vector<std::uintmax_t> boundaries = write_small_recording(path, 4);
  const std::vector<char> bytes = read_bytes(path);
  for (std::size_t at = 0; at < bytes.size(); ++at) {
    std::vector<unsigned char> damaged(bytes.begin(), bytes.end());
    damaged[at] ^= 0x5A;
    try {
      parse_recording(damaged, bad_path);
      ADD_FAILURE() << "flip at byte " << at << " went unnoticed";
    } catch (const InputError& error) {
      ASSERT_EQ(error.field().rfind("byte ", 0), 0u) << error.what();
      const std::size_t reported = std::stoul(error.field().substr(5));
      // The report points into the damaged record (or the header), never past the damage.
      std::size_t record_start = 0;
      for (std::uintmax_t b : boundaries) {
        if (b <= at) record_start = b;
      }
      EXPECT_LE(reported, at) << error.what();
      EXPECT_GE(reported, at < boundaries.front() ? 0 : record_start) << error.what();
    }
  }
  std::vector<char> damaged = bytes;
  damaged[bytes.size() / 2] ^= 0x01;  // and one real damaged file
  write_bytes(bad_path, damaged, damaged.size());
  EXPECT_THROW(read_recording(bad_path), InputError);
  fs::remove(path);
  fs::remove(bad_path);
}

TEST(Recording, WrongMagicOrVersionIsRefusedClearly) {
  const std::string path = temp_path("magic.lkrec");
  write_small_recording(path, 1);
  std::vector<char> bytes = read_bytes(path);
  std::vector<char> wrong_magic = bytes;
  wrong_magic[0] = 'X';
  write_bytes(path, wrong_magic, wrong_magic.size());
  try {
    read_recording(path);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.source(), path);
    EXPECT_NE(std::string(error.what()).find("not a lapknot recording"), std::string::npos) << error.what();
  }
  std::vector<char> newer = bytes;
  newer[8] = 3;  // version u16 little-endian at byte 8
  write_bytes(path, newer, newer.size());
  try {
    read_recording(path);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.field(), "byte 8");
    EXPECT_NE(std::string(error.what()).find("version 3 is not supported; this build reads versions 1 to 2"), std::string::npos)
        << error.what();
  }
  EXPECT_THROW(read_recording(temp_path("missing.lkrec")), InputError);
  fs::remove(path);
}

// Issue 28.6: a replay uses the recorded limits, so a header's force limit must not switch the
// clamp off: NaN or 1e308 there is refused naming the instrument, the field and the byte.
TEST(Recording, ForceLimitsOutsideTheSafeRangeAreRefused) {
  const std::string path = temp_path("limits.lkrec");
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(), 1e308, -2.0}) {
    RecordingHeader header = two_instrument_header();
    header.instruments[0].limits.max_force_norm_N = bad;
    { RecordingWriter writer(path, header); }
    try {
      read_recording(path);
      ADD_FAILURE() << "accepted a force limit of " << bad;
    } catch (const InputError& error) {
      EXPECT_EQ(error.source(), path);
      EXPECT_EQ(error.field().rfind("byte ", 0), 0u) << error.what();
      EXPECT_NE(std::string(error.what()).find("instrument 'left': max_force_norm_N"), std::string::npos) << error.what();
      EXPECT_NE(std::string(error.what()).find("from 0 to 30"), std::string::npos) << error.what();
    }
  }
  fs::remove(path);
}

TEST(RecordingWriter, FlushesEveryNRecords) {
  const std::string path = temp_path("flush.lkrec");
  RecordingWriterConfig config;
  config.flush_every_records = 4;
  RecordingWriter writer(path, two_instrument_header(), config);
  const auto header_size = fs::file_size(path);
  const DeviceSample samples[2];
  const ReadStatus statuses[2] = {ReadStatus::ok, ReadStatus::ok};
  const ForceCommand forces[2];
  for (std::uint64_t tick = 0; tick < 3; ++tick) writer.write_tick(tick, samples, statuses, forces);
  EXPECT_EQ(fs::file_size(path), header_size);  // still buffered
  writer.write_tick(3, samples, statuses, forces);
  EXPECT_GT(fs::file_size(path), header_size);
  const auto after_four = fs::file_size(path);
  const Recording partial = read_recording(path);  // readable while the writer is still open
  EXPECT_TRUE(partial.truncated);
  EXPECT_EQ(partial.ticks.size(), 4u);
  writer.close();
  EXPECT_GT(fs::file_size(path), after_four);
  EXPECT_FALSE(read_recording(path).truncated);
  fs::remove(path);
}

TEST(RecordingWriter, WritingTicksAndEventsDoesNotAllocate) {
  const std::string path = temp_path("noalloc.lkrec");
  RecordingWriterConfig config;
  config.flush_every_records = 500;
  RecordingWriter writer(path, two_instrument_header(), config);
  const DeviceSample samples[2];
  const ReadStatus statuses[2] = {ReadStatus::ok, ReadStatus::ok};
  const ForceCommand forces[2];
  const RecordedEvent event{0, EventKind::release, 1, 9, std::string(kMaxEventText, 'e')};
  test::count_allocations(true);
  for (std::uint64_t tick = 0; tick < 3000; ++tick) {
    writer.write_tick(tick, samples, statuses, forces);
    if (tick % 97 == 0) writer.write_event(event);
  }
  test::count_allocations(false);
  EXPECT_EQ(test::allocation_count(), 0);
  writer.close();
  EXPECT_EQ(read_recording(path).ticks.size(), 3000u);
  fs::remove(path);
}

TEST(Recording, ADirectoryOrADeviceIsNamedAsOneNotRead) {
  // Issue 28.9: a directory given as the recording was an internal error (exit 4); a device such as
  // /dev/zero would be read until memory runs out.
  const std::string dir = temp_path("a-directory.lkrec");
  fs::create_directories(dir);
  try {
    read_recording(dir);
    ADD_FAILURE() << "a directory was read as a recording";
  } catch (const lapknot::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory, not a recording"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
  try {
    read_recording("/dev/zero");
    ADD_FAILURE() << "/dev/zero was read as a recording";
  } catch (const lapknot::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is not a regular file"), std::string::npos) << e.what();
  }
}

TEST(RecordingWriter, ABrokenPreconditionIsABugError) {
  const std::string path = temp_path("bug.lkrec");
  RecordingWriter writer = flushing_writer(path, 1000);
  const BlankTick blank;
  // One sample short of the header's two instruments.
  EXPECT_THROW(writer.write_tick(0, std::span<const DeviceSample>(blank.samples, 1), blank.statuses, blank.forces),
               lapknot::BugError);
  writer.close();
  EXPECT_THROW(blank.write(writer, 0), lapknot::BugError);
  EXPECT_THROW(writer.write_event({}), lapknot::BugError);
  fs::remove(path);
}

TEST(RecordingWriter, AFailedWriteThrowsOnceAndKeepsWhatWasWritten) {
  const std::string path = temp_path("full.lkrec");
  RecordingWriter writer = flushing_writer(path, 10);
  const BlankTick blank;
  for (std::uint64_t tick = 0; tick < 30; ++tick) blank.write(writer, tick);  // 3 flushes
  ASSERT_TRUE(lapknot::test::fill_disk_under(path));
  std::uint64_t tick = 30;
  try {
    for (; tick < 60; ++tick) blank.write(writer, tick);
    ADD_FAILURE() << "no write failed on a full disk";
  } catch (const lapknot::InputError& e) {
    EXPECT_EQ(tick, 39u);  // the fourth flush
    EXPECT_NE(std::string(e.what()).find("cannot write the recording: No space left on device"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(writer.failed());
  EXPECT_EQ(writer.failure(), "cannot write the recording: No space left on device");
  // Reported once: later writes and close() do nothing.
  EXPECT_NO_THROW(blank.write(writer, 40));
  EXPECT_NO_THROW(writer.write_event({40, EventKind::custom, kNoInstrument, 1, "after"}));
  EXPECT_NO_THROW(writer.close());
  const Recording kept = read_recording(path);
  EXPECT_TRUE(kept.truncated);
  EXPECT_EQ(kept.ticks.size(), 30u);
  fs::remove(path);
}

}  // namespace
}  // namespace lapknot::hw
