// The installation's recording key and HMAC-SHA-256 signing (recording_key.hpp).
#include <lapknot/common/error.hpp>
#include <lapknot/hw/recording_key.hpp>

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace lapknot::hw {

namespace {

void init_sodium() {
  // Thread-safe and idempotent (1 when already initialised).
  if (sodium_init() < 0) throw std::runtime_error("libsodium: sodium_init failed");
}

std::string octal(unsigned mode) {
  char text[8];
  std::snprintf(text, sizeof text, "%04o", mode & 07777u);
  return text;
}

constexpr const char* kKeyIdText = "lapknot recording key id";

}  // namespace

struct RecordingSigner::State {
  crypto_auth_hmacsha256_state hmac;
};

std::uint64_t RecordingKey::id() const {
  init_sodium();
  unsigned char mac[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_state state;
  crypto_auth_hmacsha256_init(&state, bytes.data(), bytes.size());
  crypto_auth_hmacsha256_update(&state, reinterpret_cast<const unsigned char*>(kKeyIdText), std::strlen(kKeyIdText));
  crypto_auth_hmacsha256_final(&state, mac);
  std::uint64_t id = 0;
  for (int i = 0; i < 8; ++i) id |= std::uint64_t{mac[i]} << (8 * i);
  return id;
}

RecordingKey load_recording_key(const std::string& path) {
  const std::string remedy = "; a recording key is 32 random bytes that only its owner may read (mode 0600)";
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) {
    const int error = errno;
    throw InputError(path, "recording key", std::string("cannot be read: ") + std::strerror(error) + remedy);
  }
  struct stat info {};
  RecordingKey key;
  key.path = path;
  std::string problem;
  if (::fstat(fd, &info) != 0) {
    problem = std::string("cannot be examined: ") + std::strerror(errno);
  } else if (!S_ISREG(info.st_mode)) {
    problem = "is not a regular file";
  } else if ((info.st_mode & 077) != 0) {
    problem = "has permissions " + octal(info.st_mode) +
              ", wider than owner-only (0600): others could read it and sign recordings as this installation; "
              "make a new key (remove the file; recordings signed with it then no longer verify) or, if nobody else "
              "could have read it, chmod 600 " + path;
  } else if (info.st_uid != ::geteuid()) {
    problem = "belongs to another user (uid ";  // built in steps: GCC 12's false -Wrestrict on "..." + to_string
    problem += std::to_string(info.st_uid) + "); the key is its owner's";
  } else if (info.st_size != static_cast<off_t>(kRecordingKeyBytes)) {
    problem = "is ";
    problem += std::to_string(info.st_size) + " bytes, not the 32 bytes of a recording key (damaged, or another file)";
  } else if (::read(fd, key.bytes.data(), key.bytes.size()) != static_cast<ssize_t>(key.bytes.size())) {
    problem = std::string("cannot be read whole: ") + std::strerror(errno);
  }
  ::close(fd);
  if (!problem.empty()) {
    sodium_memzero(key.bytes.data(), key.bytes.size());
    throw InputError(path, "recording key", problem);
  }
  return key;
}

RecordingKey load_or_create_recording_key(const std::string& path) {
  init_sodium();
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) {
    std::error_code error;
    std::filesystem::create_directories(parent, error);
    if (error) throw InputError(path, "recording key", "cannot make its folder " + parent.string() + ": " + error.message());
  }
  // Written to a private temporary name, then linked in place: a reader never sees a half key, and
  // of two first uses at once the first link wins and the second reads that key.
  const std::string temporary = path + ".new-" + std::to_string(::getpid());
  ::unlink(temporary.c_str());  // left by a process of this number that died between open and link
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    const int error = errno;
    if (std::filesystem::exists(path)) return load_recording_key(path);
    throw InputError(path, "recording key", std::string("cannot be created: ") + std::strerror(error));
  }
  std::array<unsigned char, kRecordingKeyBytes> bytes{};
  randombytes_buf(bytes.data(), bytes.size());
  const bool written = ::fchmod(fd, 0600) == 0 && ::write(fd, bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size()) &&
                       ::fsync(fd) == 0;
  const int error = errno;
  ::close(fd);
  sodium_memzero(bytes.data(), bytes.size());
  if (!written) {
    ::unlink(temporary.c_str());
    throw InputError(path, "recording key", std::string("cannot be written: ") + std::strerror(error));
  }
  const bool linked = ::link(temporary.c_str(), path.c_str()) == 0;
  const int link_error = errno;
  ::unlink(temporary.c_str());
  if (!linked && link_error != EEXIST) {
    throw InputError(path, "recording key", std::string("cannot be created: ") + std::strerror(link_error));
  }
  return load_recording_key(path);
}

RecordingSigner::RecordingSigner(const RecordingKey& key) : state_(new State), key_id_(key.id()) {
  init_sodium();
  crypto_auth_hmacsha256_init(&state_->hmac, key.bytes.data(), key.bytes.size());
}

RecordingSigner::~RecordingSigner() {
  sodium_memzero(state_, sizeof *state_);
  delete state_;
}

void RecordingSigner::update(std::span<const unsigned char> bytes) {
  crypto_auth_hmacsha256_update(&state_->hmac, bytes.data(), bytes.size());
}

std::array<unsigned char, kRecordingMacBytes> RecordingSigner::finish() {
  std::array<unsigned char, kRecordingMacBytes> mac{};
  crypto_auth_hmacsha256_final(&state_->hmac, mac.data());
  return mac;
}

}  // namespace lapknot::hw
