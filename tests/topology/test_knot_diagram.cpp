// Gauss codes, Reidemeister simplification and the Kauffman bracket / Jones polynomial.
#include "lapknot/topology/knot_diagram.hpp"

#include <gtest/gtest.h>

#include "lapknot/topology/knot_strands.hpp"
#include "lapknot/topology/knot_table.hpp"

namespace lapknot::topology {
namespace {

LaurentPolynomial one() { return LaurentPolynomial::monomial(1, 0); }

GaussCode braid(int strands, std::vector<int> letters) { return gauss_code({strands, std::move(letters), StrandClosure::braid}); }

TEST(KnotDiagram, PositiveTrefoilIsRightHandedWithTheTextbookJones) {
  // sigma_1^3: three crossings, all positive by the direction rule, and V = t + t^3 - t^4.
  const GaussCode trefoil = braid(2, {1, 1, 1});
  ASSERT_EQ(trefoil.crossing_count(), 3);
  for (int s : trefoil.signs) EXPECT_EQ(s, 1);
  EXPECT_EQ(writhe(trefoil), 3);
  EXPECT_EQ(*jones_polynomial(trefoil), LaurentPolynomial::from_terms({{1, 1}, {3, 1}, {4, -1}}));
  EXPECT_EQ(*jones_polynomial(braid(2, {-1, -1, -1})), LaurentPolynomial::from_terms({{-1, 1}, {-3, 1}, {-4, -1}}));
}

TEST(KnotDiagram, ACodeThatNoPlanarCurveDrawsHasNoJonesPolynomial) {
  // The virtual trefoil O1 O2 U1 U2 (both crossings positive): no closed planar curve meets two
  // crossings in the order 1 2 1 2, and its normalised bracket (-A^3)^(-2) <D> has exponents of A
  // that are not multiples of 4, so "V(t)" would have fractional powers of t (virtual knot
  // theory). A tracker that loses a crossing's partner can make such a code.
  GaussCode virtual_trefoil;
  virtual_trefoil.events = {{0, true}, {1, true}, {0, false}, {1, false}};
  virtual_trefoil.signs = {1, 1};
  ASSERT_TRUE(kauffman_bracket(virtual_trefoil).has_value());
  bool quarter_powers = true;
  for (const auto& [exponent, coefficient] : kauffman_bracket(virtual_trefoil)->shifted(-6).terms()) {
    quarter_powers = quarter_powers && exponent % 4 == 0;
  }
  EXPECT_FALSE(quarter_powers);
  EXPECT_FALSE(jones_polynomial(virtual_trefoil).has_value());
  // The same crossings met in a planar order, O1 U1 O2 U2: two kinks of an unknot, V = 1.
  GaussCode kinks;
  kinks.events = {{0, true}, {0, false}, {1, true}, {1, false}};
  kinks.signs = {1, 1};
  ASSERT_TRUE(jones_polynomial(kinks).has_value());
  EXPECT_EQ(*jones_polynomial(kinks), LaurentPolynomial::monomial(1, 0));
}

TEST(KnotDiagram, BraidWordsAgreeWithTheTableFromConwayNotation) {
  // Independent diagrams of the same knots: braid words versus the 4-plats of the table.
  EXPECT_EQ(*jones_polynomial(braid(3, {1, -2, 1, -2})), find_prime_knot("4_1")->jones);
  EXPECT_EQ(*jones_polynomial(braid(2, {1, 1, 1, 1, 1})), find_prime_knot("5_1")->jones);
  EXPECT_EQ(*jones_polynomial(braid(2, {1, 1, 1, 1, 1, 1, 1})), find_prime_knot("7_1")->jones);
  const LaurentPolynomial five_two = *jones_polynomial(braid(3, {1, 1, 1, 2, -1, 2}));
  EXPECT_TRUE(five_two == find_prime_knot("5_2")->jones || five_two == find_prime_knot("5_2")->jones.mirrored());
}

TEST(KnotDiagram, KinksHaveBracketMinusACubedAndTrivialJones) {
  // A single curl: <D> = -A^(3w); the writhe normalisation cancels it.
  for (int sign : {1, -1}) {
    GaussCode kink;
    kink.events = {{0, true}, {0, false}};
    kink.signs = {sign};
    EXPECT_EQ(*kauffman_bracket(kink), LaurentPolynomial::monomial(-1, 3 * sign));
    EXPECT_EQ(*jones_polynomial(kink), one());
    EXPECT_EQ(simplified(kink).crossing_count(), 0);
  }
}

TEST(KnotDiagram, RemovesBigonsButNotClasps) {
  // One strand passes over two crossings in a row, the other under both: Reidemeister II.
  GaussCode bigon;
  bigon.events = {{0, true}, {1, true}, {0, false}, {1, false}};
  bigon.signs = {1, -1};
  EXPECT_EQ(simplified(bigon).crossing_count(), 0);
  EXPECT_EQ(*jones_polynomial(bigon), one());
  // The same sequence with equal signs is no bigon and must stay.
  GaussCode same = bigon;
  same.signs = {1, 1};
  EXPECT_EQ(simplified(same).crossing_count(), 2);
  // A trefoil is reduced already; a trefoil with a bigon and a kink appended reduces back to it.
  const GaussCode trefoil = braid(2, {1, 1, 1});
  EXPECT_EQ(simplified(trefoil).crossing_count(), 3);
  const GaussCode padded = braid(3, {1, 1, 1, 2, -2, 2});
  EXPECT_EQ(padded.crossing_count(), 6);
  const GaussCode reduced = simplified(padded);
  EXPECT_EQ(reduced.crossing_count(), 3);
  EXPECT_EQ(*jones_polynomial(reduced), *jones_polynomial(trefoil));
  EXPECT_EQ(*jones_polynomial(padded), *jones_polynomial(trefoil));
}

TEST(KnotDiagram, MirrorInvertsTheVariable) {
  for (const PrimeKnot& k : prime_knot_table()) {
    const StrandWord word = rational_knot_word(k.conway);
    EXPECT_EQ(*jones_polynomial(gauss_code(mirrored(word))), jones_polynomial(gauss_code(word))->mirrored()) << k.name;
  }
}

TEST(KnotDiagram, MonotoneBasePoint) {
  EXPECT_FALSE(has_monotone_base_point(braid(2, {1, 1, 1})));
  // Alternating diagrams of knots never have one; a bigon does (over, over first).
  GaussCode bigon;
  bigon.events = {{0, true}, {1, true}, {0, false}, {1, false}};
  bigon.signs = {1, -1};
  EXPECT_TRUE(has_monotone_base_point(bigon));
  // Over-first only from the second event on: 0u 1o 0o 1u -> from event 1: 1o 0o 1u 0u.
  GaussCode rotated;
  rotated.events = {{0, false}, {1, true}, {0, true}, {1, false}};
  rotated.signs = {1, -1};
  EXPECT_TRUE(has_monotone_base_point(rotated));
}

TEST(KnotDiagram, TooComplexIsReportedNotGroundThrough) {
  const GaussCode seven = gauss_code(rational_knot_word({2, 1, 1, 1, 2}));
  JonesOptions tiny;
  tiny.max_boundary_states = 1;
  EXPECT_FALSE(jones_polynomial(seven, tiny).has_value());
  EXPECT_TRUE(jones_polynomial(seven).has_value());
}

}  // namespace
}  // namespace lapknot::topology
