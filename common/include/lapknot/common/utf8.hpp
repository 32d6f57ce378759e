#pragma once
// Text that enters the database must be valid UTF-8 (issue 28.7): a name with a stray byte such as
// 0xFF was stored, then made every JSON and xAPI export of its cohort fail. Input is checked where
// it is stored (db::Database); exports replace what was stored before with U+FFFD.
#include <cstddef>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

#include "lapknot/common/error.hpp"

namespace lapknot {

// The offset of the first byte that does not belong to a well-formed UTF-8 sequence (RFC 3629: no
// overlong forms, no surrogates, nothing above U+10FFFF), or nullopt when all of `text` is valid.
inline std::optional<std::size_t> first_invalid_utf8(std::string_view text) {
  std::size_t i = 0;
  while (i < text.size()) {
    const auto lead = static_cast<unsigned char>(text[i]);
    std::size_t length = 0;
    unsigned char low = 0x80, high = 0xBF;  // the allowed range of the second byte
    if (lead < 0x80) {
      length = 1;
    } else if (lead >= 0xC2 && lead <= 0xDF) {
      length = 2;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      length = 3;
      if (lead == 0xE0) low = 0xA0;   // overlong
      if (lead == 0xED) high = 0x9F;  // surrogates
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      length = 4;
      if (lead == 0xF0) low = 0x90;   // overlong
      if (lead == 0xF4) high = 0x8F;  // above U+10FFFF
    } else {
      return i;
    }
    if (i + length > text.size()) return i;
    for (std::size_t k = 1; k < length; ++k) {
      const auto c = static_cast<unsigned char>(text[i + k]);
      if (k == 1 ? (c < low || c > high) : (c < 0x80 || c > 0xBF)) return i;
    }
    i += length;
  }
  return std::nullopt;
}

// Throws InputError(source, field, ...) naming the first invalid byte and its offset.
inline void require_utf8(const std::string& source, const std::string& field, std::string_view text) {
  const auto bad = first_invalid_utf8(text);
  if (!bad) return;
  char byte[8];
  std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(text[*bad]));
  throw InputError(source, field,
                   "is not valid UTF-8 text (byte " + std::string(byte) + " at offset " + std::to_string(*bad) +
                       "); give the text in UTF-8");
}

}  // namespace lapknot
