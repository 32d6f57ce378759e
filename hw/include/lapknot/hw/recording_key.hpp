#pragma once
// The installation's recording key and recording signatures (issue 22.5; docs/recording.md,
// "Signatures"). A recording lapknot writes ends, after its end record, with a signature record:
// HMAC-SHA-256 (libsodium's crypto_auth_hmacsha256) under a 32-byte key that the installation
// holds, over every byte of the file before that record. A recording changed after it was written
// (one byte anywhere), or made with another installation's key, does not verify.
//
// The key is a file of exactly 32 random bytes (libsodium's randombytes_buf), made at first use
// with mode 0600, and refused when its permissions let anyone but its owner read or write it, or
// when its size is not 32 bytes: a key others can read signs their fabrications too.
#include <array>
#include <cstdint>
#include <span>
#include <string>

namespace lapknot::hw {

inline constexpr std::size_t kRecordingKeyBytes = 32;
inline constexpr std::size_t kRecordingMacBytes = 32;

struct RecordingKey {
  std::array<unsigned char, kRecordingKeyBytes> bytes{};
  std::string path;  // where it was read from, for messages
  // Names the key without revealing it: the first 8 bytes of HMAC-SHA-256 under the key of a fixed
  // text. Stored in each signature, so that a recording signed with another key says so.
  std::uint64_t id() const;
};

// Reads the key at path. Throws InputError(path, ...) when it is missing, not a regular file,
// readable or writable by group or others ("permissions 0644 are wider than owner-only (0600)"),
// or not 32 bytes long.
RecordingKey load_recording_key(const std::string& path);
// The same, creating the key first if there is none (its directory too): 32 random bytes, mode
// 0600, written whole or not at all (O_EXCL, so two first uses at once make one key).
RecordingKey load_or_create_recording_key(const std::string& path);

// HMAC-SHA-256 of bytes under key, computed in parts (the recording writer signs what it writes).
class RecordingSigner {
 public:
  explicit RecordingSigner(const RecordingKey& key);
  ~RecordingSigner();
  RecordingSigner(const RecordingSigner&) = delete;
  RecordingSigner& operator=(const RecordingSigner&) = delete;
  void update(std::span<const unsigned char> bytes);
  std::array<unsigned char, kRecordingMacBytes> finish();
  std::uint64_t key_id() const { return key_id_; }

 private:
  struct State;
  State* state_;
  std::uint64_t key_id_;
};

enum class SignatureCheck {
  kValid,      // signed with this key, unchanged since
  kUnsigned,   // no signature record (format version 1, or written without a key)
  kOtherKey,   // signed with another key (another installation's)
  kChanged,    // signed with this key, but the bytes are not the ones it signed
};

// Checks a whole recording file's bytes (format in docs/recording.md) against key: the MAC of a
// signed file is checked before anything is parsed, so a byte changed anywhere before the signature
// is kChanged; a file without a sound signature record is parsed to tell an unsigned one from a
// damaged one (an InputError naming the byte, as read_recording's).
SignatureCheck check_recording_signature(std::span<const unsigned char> file, const RecordingKey& key, const std::string& source);

// Whether the file ends with a sound signature record (its frame and CRC; not whether it verifies).
bool has_signature_record(std::span<const unsigned char> file);

// For an InputError(recording, "signature", ...): "does not verify: the recording was changed after
// it was written (or signed with another installation's key) ..." and so on; "" for kValid.
std::string signature_problem(SignatureCheck check, const RecordingKey& key, std::span<const unsigned char> file);

}  // namespace lapknot::hw
