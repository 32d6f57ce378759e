// Signed recordings (issue 22.5): the installation's key file (made 0600 at first use, refused when
// wider or of the wrong size), a signature that verifies, one flipped byte anywhere and another
// installation's key refused, unsigned and version-1 files told apart.
#include <lapknot/common/error.hpp>
#include <lapknot/hw/recording.hpp>
#include <lapknot/hw/recording_key.hpp>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

namespace lapknot::hw {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("lapknot_sign_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::vector<unsigned char> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

unsigned mode_of(const fs::path& path) {
  struct stat info {};
  EXPECT_EQ(::stat(path.c_str(), &info), 0);
  return info.st_mode & 07777u;
}

// A small two-instrument recording: 20 ticks and two events, signed with `key` (or not).
void write_recording(const fs::path& path, const RecordingKey* key) {
  RecordingHeader header;
  header.scene_hash = 42;
  header.program_version = "lapknot test";
  header.instruments = {{"left", "scripted", DeviceLimits{}}, {"right", "scripted", DeviceLimits{}}};
  RecordingWriterConfig config;
  config.flush_every_records = 3;
  config.signing_key = key;
  RecordingWriter writer(path.string(), header, config);
  for (std::uint64_t tick = 0; tick < 20; ++tick) {
    DeviceSample samples[2];
    samples[0].insertion_depth_m = 0.01 * static_cast<double>(tick);
    samples[1].roll_rad = -0.1 * static_cast<double>(tick);
    const ReadStatus statuses[2] = {ReadStatus::ok, ReadStatus::ok};
    const ForceCommand forces[2];
    writer.write_tick(tick, samples, statuses, forces);
    if (tick % 10 == 5) writer.write_event({tick, EventKind::grasp, 0, 7, "thread"});
  }
  writer.close();
}

SignatureCheck check(const std::vector<unsigned char>& bytes, const RecordingKey& key) {
  return check_recording_signature(bytes, key, "test.lkrec");
}

TEST(RecordingKey, IsMadeAtFirstUseOwnerOnlyAndThenReadBack) {
  const fs::path dir = scratch("create");
  const fs::path path = dir / "sub" / "lapknot.db.key";  // its folder is made too
  const RecordingKey made = load_or_create_recording_key(path.string());
  ASSERT_TRUE(fs::exists(path));
  EXPECT_EQ(mode_of(path), 0600u);
  EXPECT_EQ(fs::file_size(path), kRecordingKeyBytes);
  const RecordingKey again = load_or_create_recording_key(path.string());
  EXPECT_EQ(again.bytes, made.bytes) << "the second use reads the key, it makes no new one";
  EXPECT_EQ(load_recording_key(path.string()).id(), made.id());
  const RecordingKey other = load_or_create_recording_key((dir / "other.key").string());
  EXPECT_NE(other.bytes, made.bytes) << "random, per installation";
  EXPECT_NE(other.id(), made.id());
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "sub"), fs::directory_iterator{}), 1) << "no temporary left";
  fs::remove_all(dir);
}

TEST(RecordingKey, WiderPermissionsOrAWrongSizeAreRefusedByName) {
  const fs::path dir = scratch("refuse");
  const fs::path path = dir / "t.db.key";
  load_or_create_recording_key(path.string());
  for (const fs::perms wide : {fs::perms::group_read, fs::perms::others_read, fs::perms::others_write}) {
    fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write | wide);
    try {
      load_or_create_recording_key(path.string());
      ADD_FAILURE() << "a key others may use was accepted";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_EQ(e.source(), path.string());
      EXPECT_NE(message.find("wider than owner-only (0600)"), std::string::npos) << message;
    }
  }
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read | fs::perms::others_read);
  try {
    load_recording_key(path.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("has permissions 0644"), std::string::npos) << e.what();
  }
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write);
  fs::resize_file(path, 31);
  try {
    load_recording_key(path.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is 31 bytes, not the 32 bytes of a recording key"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_recording_key((dir / "missing.key").string()), InputError);
  fs::remove_all(dir);
}

TEST(RecordingSignature, ASignedRecordingVerifiesAndReadsAsTheUnsignedOne) {
  const fs::path dir = scratch("roundtrip");
  const RecordingKey key = load_or_create_recording_key((dir / "k").string());
  write_recording(dir / "signed.lkrec", &key);
  write_recording(dir / "plain.lkrec", nullptr);
  const auto signed_bytes = read_bytes(dir / "signed.lkrec");
  const auto plain_bytes = read_bytes(dir / "plain.lkrec");
  EXPECT_EQ(check(signed_bytes, key), SignatureCheck::kValid);
  EXPECT_EQ(check(plain_bytes, key), SignatureCheck::kUnsigned);
  EXPECT_FALSE(has_signature_record(plain_bytes));
  EXPECT_TRUE(has_signature_record(signed_bytes));
  // The signature is one record after the end record, and changes nothing before it.
  ASSERT_EQ(signed_bytes.size(), plain_bytes.size() + 50);
  EXPECT_TRUE(std::equal(plain_bytes.begin(), plain_bytes.end(), signed_bytes.begin()));
  const Recording r = read_recording((dir / "signed.lkrec").string());
  const Recording p = read_recording((dir / "plain.lkrec").string());
  EXPECT_TRUE(r.is_signed);
  EXPECT_FALSE(p.is_signed);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.signing_key_id, key.id());
  EXPECT_EQ(r.signed_bytes, plain_bytes.size());
  EXPECT_EQ(r.valid_bytes, p.valid_bytes) << "the good data ends where the unsigned file's does";
  EXPECT_EQ(r.ticks, p.ticks);
  ASSERT_EQ(r.events.size(), p.events.size());
  EXPECT_EQ(r.format_version, kRecordingVersion);
  fs::remove_all(dir);
}

// Every byte of a signed file, flipped: never valid, never taken for unsigned. A flip before the
// signature record fails the MAC (changed); one inside the signature record fails that record's
// CRC, and the file is refused as damaged by the reader (an InputError naming the byte).
TEST(RecordingSignature, OneFlippedByteAnywhereIsRefused) {
  const fs::path dir = scratch("flip");
  const RecordingKey key = load_or_create_recording_key((dir / "k").string());
  write_recording(dir / "signed.lkrec", &key);
  const auto bytes = read_bytes(dir / "signed.lkrec");
  int changed = 0, damaged = 0;
  for (std::size_t at = 0; at < bytes.size(); ++at) {
    for (const unsigned char flip : {0x01, 0x80}) {
      auto copy = bytes;
      copy[at] ^= flip;
      try {
        const SignatureCheck result = check(copy, key);
        ASSERT_EQ(result, SignatureCheck::kChanged) << "byte " << at << " of " << bytes.size() << " flipped";
        ++changed;
      } catch (const InputError&) {
        ++damaged;
      }
    }
  }
  EXPECT_EQ(changed, 2 * static_cast<int>(bytes.size() - 50)) << "every byte before the signature record";
  EXPECT_EQ(damaged, 2 * 50) << "every byte of the signature record";
  const std::string message = signature_problem(SignatureCheck::kChanged, key, bytes);
  EXPECT_NE(message.find("does not verify: the recording was changed after it was written"), std::string::npos)
      << message;
  fs::remove_all(dir);
}

TEST(RecordingSignature, AnotherInstallationsKeyIsRefusedAndNamed) {
  const fs::path dir = scratch("other");
  const RecordingKey mine = load_or_create_recording_key((dir / "mine.key").string());
  const RecordingKey theirs = load_or_create_recording_key((dir / "theirs.key").string());
  write_recording(dir / "theirs.lkrec", &theirs);
  const auto bytes = read_bytes(dir / "theirs.lkrec");
  EXPECT_EQ(check(bytes, theirs), SignatureCheck::kValid);
  EXPECT_EQ(check(bytes, mine), SignatureCheck::kOtherKey);
  const std::string message = signature_problem(SignatureCheck::kOtherKey, mine, bytes);
  EXPECT_NE(message.find("does not verify: the recording was signed with another installation's key"), std::string::npos) << message;
  char ids[64];
  std::snprintf(ids, sizeof ids, "signed with key %016llx", static_cast<unsigned long long>(theirs.id()));
  EXPECT_NE(message.find(ids), std::string::npos) << message;
  fs::remove_all(dir);
}

// Format version 1 (no signature record) is still read, as unsigned; a signature record in a
// version-1 file, or anything after a signature record, is damage.
TEST(RecordingSignature, Version1FilesAreReadAsUnsigned) {
  const fs::path dir = scratch("v1");
  const RecordingKey key = load_or_create_recording_key((dir / "k").string());
  write_recording(dir / "plain.lkrec", nullptr);
  auto plain = read_bytes(dir / "plain.lkrec");
  plain[8] = 1;  // u16 version, little-endian
  const Recording r = parse_recording(plain, "v1.lkrec");
  EXPECT_EQ(r.format_version, 1);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(check(plain, key), SignatureCheck::kUnsigned);
  write_recording(dir / "signed.lkrec", &key);
  auto signed_v1 = read_bytes(dir / "signed.lkrec");
  signed_v1[8] = 1;
  EXPECT_THROW(parse_recording(signed_v1, "v1-signed.lkrec"), InputError);
  auto appended = read_bytes(dir / "signed.lkrec");
  appended.push_back(0);
  EXPECT_THROW(parse_recording(appended, "appended.lkrec"), InputError);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lapknot::hw
