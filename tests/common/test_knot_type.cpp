// KnotType and ThrowSense: each value has one spelling, the parse gives back what to_string wrote,
// and an unknown spelling (or one outside the allowed set) is refused naming the source, the field
// and every allowed spelling.
#include <gtest/gtest.h>

#include <lapknot/common/knot_type.hpp>

#include <set>
#include <sstream>
#include <string>

namespace lapknot {
namespace {

TEST(KnotType, EveryTypeHasItsOwnSpellingAndParsesBackToItself) {
  std::set<std::string_view> seen;
  for (const KnotType type : kKnotTypes) {
    const std::string_view name = to_string(type);
    EXPECT_NE(name, "?") << static_cast<int>(type) << " has no spelling";
    EXPECT_TRUE(seen.insert(name).second) << name << " spells two types";
    EXPECT_EQ(parse_knot_type(name, "f.json", "knot"), type) << name;
  }
  EXPECT_EQ(seen.size(), static_cast<std::size_t>(KnotType::kTooComplex) + 1) << "kKnotTypes lists every enumerator";
}

TEST(KnotType, TheSpellingsAreTheClassifiersSurgicalNames) {
  EXPECT_EQ(to_string(KnotType::kUnknot), "unknot");
  EXPECT_EQ(to_string(KnotType::kOverhand), "overhand");
  EXPECT_EQ(to_string(KnotType::kSurgeon), "surgeon");
  EXPECT_EQ(to_string(KnotType::kFlsIntracorporeal), "fls-intracorporeal");
  EXPECT_EQ(to_string(KnotType::kTooComplex), "too-complex");
  std::ostringstream out;
  out << KnotType::kDoubleOverhand << ' ' << ThrowSense::kLeft;
  EXPECT_EQ(out.str(), "double-overhand left");
}

TEST(KnotType, TheOldSpellingsOfNoKnotAreRefused) {
  for (const std::string old : {"none", "", "surgeons", "Square", " square"}) {
    try {
      parse_knot_type(old, "attempts.db", "attempts.knot_type");
      ADD_FAILURE() << "'" << old << "' was accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), "attempts.db");
      EXPECT_EQ(e.field(), "attempts.knot_type");
      const std::string what = e.what();
      EXPECT_NE(what.find("unknown knot type '" + old + "'"), std::string::npos) << what;
      EXPECT_NE(what.find("(allowed: unknot, overhand, square, granny, double-overhand, surgeon, surgeon-granny, "
                          "figure-eight, fls-intracorporeal, other, too-complex)"),
                std::string::npos)
          << what;
    }
  }
}

TEST(KnotType, AnAllowedSubsetIsWhatTheRefusalNames) {
  EXPECT_EQ(find_knot_type("granny", kNamedKnots), KnotType::kGranny);
  std::string refusal;
  EXPECT_FALSE(find_knot_type("unknot", kNamedKnots, &refusal));
  EXPECT_EQ(refusal,
            "unknown knot type 'unknot' (allowed: overhand, square, granny, double-overhand, surgeon, "
            "surgeon-granny, figure-eight, fls-intracorporeal)");
  EXPECT_FALSE(find_knot_type("other", kNamedKnots));
  EXPECT_THROW(parse_knot_type("too-complex", "c.json", "exercises[0].required_knot", kNamedKnots), InputError);
}

TEST(ThrowSense, TwoSpellingsEachTheOppositeOfTheOther) {
  EXPECT_EQ(to_string(ThrowSense::kRight), "right");
  EXPECT_EQ(to_string(ThrowSense::kLeft), "left");
  for (const ThrowSense sense : kThrowSenses) {
    EXPECT_EQ(parse_throw_sense(to_string(sense), "t.json", "sense"), sense);
    EXPECT_NE(opposite(sense), sense);
    EXPECT_EQ(opposite(opposite(sense)), sense);
  }
  try {
    parse_throw_sense("R", "t.json", "throws[1].sense");
    ADD_FAILURE() << "'R' was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "throws[1].sense");
    EXPECT_NE(std::string(e.what()).find("unknown throw sense 'R' (allowed: right, left)"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace lapknot
