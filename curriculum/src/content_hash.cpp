#include "lapknot/curriculum/content_hash.hpp"

#include <cstdio>

namespace lapknot::curriculum {

std::uint64_t fnv1a64(std::string_view bytes) {
  constexpr std::uint64_t kOffsetBasis = 0xcbf29ce484222325ull;
  constexpr std::uint64_t kPrime = 0x100000001b3ull;
  std::uint64_t hash = kOffsetBasis;
  for (unsigned char byte : bytes) {
    hash ^= byte;
    hash *= kPrime;
  }
  return hash;
}

std::string content_hash(std::string_view bytes) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "fnv1a64:%016llx", static_cast<unsigned long long>(fnv1a64(bytes)));
  return buffer;
}

}  // namespace lapknot::curriculum
