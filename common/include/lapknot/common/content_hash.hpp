#pragma once
// A content hash names the exact version of a file (a curriculum, a scene) that a result was made
// under.
//
// FNV-1a 64 over the file's bytes: tiny, dependency-free and stable across platforms. It detects
// edits, not tampering (it is not cryptographic); that is all a version name needs.
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace lapknot {

inline std::uint64_t fnv1a64(std::string_view bytes) {
  constexpr std::uint64_t kOffsetBasis = 0xcbf29ce484222325ull;
  constexpr std::uint64_t kPrime = 0x100000001b3ull;
  std::uint64_t hash = kOffsetBasis;
  for (unsigned char byte : bytes) {
    hash ^= byte;
    hash *= kPrime;
  }
  return hash;
}

// "fnv1a64:" followed by 16 lower-case hex digits.
inline std::string content_hash(std::string_view bytes) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "fnv1a64:%016llx", static_cast<unsigned long long>(fnv1a64(bytes)));
  return buffer;
}

}  // namespace lapknot
