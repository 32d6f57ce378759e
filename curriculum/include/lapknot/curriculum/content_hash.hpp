#pragma once
// A content hash names the exact version of a curriculum file an attempt was scored under.
//
// FNV-1a 64 over the file's bytes: tiny, dependency-free and stable across platforms. It detects
// edits, not tampering (it is not cryptographic); that is all a version name needs.
#include <cstdint>
#include <string>
#include <string_view>

namespace lapknot::curriculum {

std::uint64_t fnv1a64(std::string_view bytes);

// "fnv1a64:" followed by 16 lower-case hex digits.
std::string content_hash(std::string_view bytes);

}  // namespace lapknot::curriculum
