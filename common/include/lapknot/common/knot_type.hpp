#pragma once
// The knot a thread holds and the sense of a throw: one type each, and one spelling each, shared by
// the classifier (assess), the curricula, the database, the web pages and the program's output.
//
// The spellings are the classifier's surgical names (domain.md section 4, docs/knots.md): the names
// in curricula (required_knot), in the database (attempts.knot_type, since schema 9; older rows'
// "none" and "" were rewritten to "unknot") and on every page. "No knot" is KnotType::kUnknot and
// nothing else; "no knot required" is an absent std::optional<KnotType>, never a knot type.
//
// A throw's sense is "right" when its crossings are positive (the right-handed trefoil 3_1, the
// unstarred factor), "left" for the mirror (3_1*): see knot_classify.hpp.
#include <array>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <string_view>

#include "lapknot/common/error.hpp"

namespace lapknot {

enum class KnotType {
  kUnknot,             // no knot: the thread closes to a circle
  kOverhand,           // a single throw (half knot): 3_1 or 3_1*
  kSquare,             // two single throws of opposite sense
  kGranny,             // two single throws of the same sense
  kDoubleOverhand,     // one double throw: 5_2 or 5_2*
  kSurgeon,            // a double throw, then a single of the opposite sense
  kSurgeonGranny,      // a double throw, then a single of the same sense
  kFigureEight,        // 4_1
  kFlsIntracorporeal,  // a double, then two singles, each of the sense opposite to the one before
  kOther,              // any other knot
  kTooComplex,         // the diagram could not be reduced within the limits: nothing is known
};

enum class ThrowSense { kRight, kLeft };

// Every knot type, in the order above; and the knots a person can be asked to tie (what a
// curriculum's required_knot may name): every one the classifier names, none of unknot, other and
// too-complex.
inline constexpr std::array<KnotType, 11> kKnotTypes = {
    KnotType::kUnknot,        KnotType::kOverhand,       KnotType::kSquare,
    KnotType::kGranny,        KnotType::kDoubleOverhand, KnotType::kSurgeon,
    KnotType::kSurgeonGranny, KnotType::kFigureEight,    KnotType::kFlsIntracorporeal,
    KnotType::kOther,         KnotType::kTooComplex};
inline constexpr std::array<KnotType, 8> kNamedKnots = {
    KnotType::kOverhand, KnotType::kSquare,        KnotType::kGranny,      KnotType::kDoubleOverhand,
    KnotType::kSurgeon,  KnotType::kSurgeonGranny, KnotType::kFigureEight, KnotType::kFlsIntracorporeal};
inline constexpr std::array<ThrowSense, 2> kThrowSenses = {ThrowSense::kRight, ThrowSense::kLeft};

// The one spelling: "unknot", "overhand", ..., "too-complex"; "right", "left". A switch, so that
// the compiler (-Wswitch) names an enumerator added without its spelling.
constexpr std::string_view to_string(KnotType type) {
  switch (type) {
    case KnotType::kUnknot:
      return "unknot";
    case KnotType::kOverhand:
      return "overhand";
    case KnotType::kSquare:
      return "square";
    case KnotType::kGranny:
      return "granny";
    case KnotType::kDoubleOverhand:
      return "double-overhand";
    case KnotType::kSurgeon:
      return "surgeon";
    case KnotType::kSurgeonGranny:
      return "surgeon-granny";
    case KnotType::kFigureEight:
      return "figure-eight";
    case KnotType::kFlsIntracorporeal:
      return "fls-intracorporeal";
    case KnotType::kOther:
      return "other";
    case KnotType::kTooComplex:
      return "too-complex";
  }
  return "?";  // not a KnotType (a cast from a bad integer)
}
constexpr std::string_view to_string(ThrowSense sense) { return sense == ThrowSense::kRight ? "right" : "left"; }

constexpr ThrowSense opposite(ThrowSense sense) {
  return sense == ThrowSense::kRight ? ThrowSense::kLeft : ThrowSense::kRight;
}

// "a, b, c": the spellings of `allowed`, for an error message.
inline std::string spellings(std::span<const KnotType> allowed) {
  std::string text;
  for (const KnotType value : allowed) (text += text.empty() ? "" : ", ") += to_string(value);
  return text;
}
inline std::string spellings(std::span<const ThrowSense> allowed) {
  std::string text;
  for (const ThrowSense value : allowed) (text += text.empty() ? "" : ", ") += to_string(value);
  return text;
}

// The one parse of a knot type's spelling. Returns the type spelt `text` when it is one of
// `allowed`; otherwise, when `refusal` is given, sets it to "unknown knot type 'x' (allowed: ...)"
// (the spellings of `allowed`) and returns nullopt: for a reader that collects its problems (the
// curriculum's). parse_knot_type below is the same, throwing.
inline std::optional<KnotType> find_knot_type(std::string_view text, std::span<const KnotType> allowed = kKnotTypes,
                                              std::string* refusal = nullptr) {
  for (const KnotType type : allowed)
    if (to_string(type) == text) return type;
  if (refusal)
    *refusal = std::string("unknown knot type '") + std::string(text) + "' (allowed: " + spellings(allowed) + ")";
  return std::nullopt;
}

// The same, throwing InputError(source, field, "unknown knot type 'x' (allowed: ...)"): source is
// the file (or "command line", or the database), field the JSON path, option or column.
inline KnotType parse_knot_type(std::string_view text, const std::string& source, const std::string& field,
                                std::span<const KnotType> allowed = kKnotTypes) {
  std::string refusal;
  if (const auto type = find_knot_type(text, allowed, &refusal)) return *type;
  throw InputError(source, field, refusal);
}

inline ThrowSense parse_throw_sense(std::string_view text, const std::string& source, const std::string& field) {
  for (const ThrowSense sense : kThrowSenses)
    if (to_string(sense) == text) return sense;
  throw InputError(
      source, field,
      std::string("unknown throw sense '") + std::string(text) + "' (allowed: " + spellings(kThrowSenses) + ")");
}

// For streams (the program's output) and GoogleTest's messages.
inline std::ostream& operator<<(std::ostream& out, KnotType type) { return out << to_string(type); }
inline std::ostream& operator<<(std::ostream& out, ThrowSense sense) { return out << to_string(sense); }

}  // namespace lapknot
