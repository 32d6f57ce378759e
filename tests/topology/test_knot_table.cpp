// The prime-knot table against published facts, and the Jones factorisation.
#include "lapknot/topology/knot_table.hpp"

#include <gtest/gtest.h>

#include <map>

#include "lapknot/topology/knot_diagram.hpp"
#include "lapknot/topology/knot_strands.hpp"

namespace lapknot::topology {
namespace {

TEST(KnotTable, DeterminantsMatchTheKnotTables) {
  // |V(-1)| from Rolfsen's / KnotInfo's tables.
  const std::map<std::string, std::int64_t> determinant = {
      {"3_1", 3},  {"4_1", 5},  {"5_1", 5},  {"5_2", 7},  {"6_1", 9},  {"6_2", 11}, {"6_3", 13},
      {"7_1", 7},  {"7_2", 11}, {"7_3", 13}, {"7_4", 15}, {"7_5", 17}, {"7_6", 19}, {"7_7", 21}};
  ASSERT_EQ(prime_knot_table().size(), determinant.size());
  for (const PrimeKnot& k : prime_knot_table()) {
    EXPECT_EQ(std::abs(k.jones.evaluate(-1)), determinant.at(k.name)) << k.name << ": " << k.jones.to_text();
    // V(1) = 1 for every knot.
    EXPECT_EQ(k.jones.evaluate(1), 1) << k.name;
    // All are alternating, so the span of V equals the crossing number (Kauffman-Murasugi-Thistlethwaite).
    EXPECT_EQ(k.jones.span(), k.crossing_number) << k.name << ": " << k.jones.to_text();
  }
}

TEST(KnotTable, KnownPolynomials) {
  EXPECT_EQ(find_prime_knot("3_1")->jones, LaurentPolynomial::from_terms({{1, 1}, {3, 1}, {4, -1}}));
  EXPECT_EQ(find_prime_knot("4_1")->jones, LaurentPolynomial::from_terms({{-2, 1}, {-1, -1}, {0, 1}, {1, -1}, {2, 1}}));
  // 5_1 is the (2,5) torus knot: t^2 + t^4 - t^5 + t^6 - t^7.
  EXPECT_EQ(find_prime_knot("5_1")->jones, LaurentPolynomial::from_terms({{2, 1}, {4, 1}, {5, -1}, {6, 1}, {7, -1}}));
  // Only 4_1 and 6_3 are amphichiral up to 7 crossings.
  for (const PrimeKnot& k : prime_knot_table()) {
    EXPECT_EQ(k.amphichiral, k.name == "4_1" || k.name == "6_3") << k.name;
    if (!k.amphichiral) {
      EXPECT_GT(k.jones.max_exponent() + k.jones.min_exponent(), 0) << k.name;
    }
  }
}

TEST(KnotTable, EntriesArePrimeAndDistinct) {
  const auto& table = prime_knot_table();
  for (std::size_t a = 0; a < table.size(); ++a) {
    const JonesFactorisation f = factorise_jones(table[a].jones);
    ASSERT_TRUE(f.found);
    ASSERT_EQ(f.factors.size(), 1u) << table[a].name;
    EXPECT_FALSE(f.ambiguous) << table[a].name;
    EXPECT_EQ(f.factors[0].name(), table[a].name);
    if (!table[a].amphichiral) {
      const JonesFactorisation m = factorise_jones(table[a].jones.mirrored());
      ASSERT_EQ(m.factors.size(), 1u);
      EXPECT_EQ(m.factors[0].name(), table[a].name + "*");
      EXPECT_EQ(m.factors[0].chirality(), "left");
    }
  }
}

TEST(KnotTable, FactorisesConnectedSums) {
  const LaurentPolynomial right = find_prime_knot("3_1")->jones;
  const LaurentPolynomial left = right.mirrored();
  const LaurentPolynomial double_throw = find_prime_knot("5_2")->jones;
  const JonesFactorisation square = factorise_jones(right * left);
  ASSERT_TRUE(square.found);
  ASSERT_EQ(square.factors.size(), 2u);
  EXPECT_EQ(square.factors[0].name(), "3_1");
  EXPECT_EQ(square.factors[1].name(), "3_1*");
  const JonesFactorisation granny = factorise_jones(left * left);
  ASSERT_EQ(granny.factors.size(), 2u);
  EXPECT_EQ(granny.factors[0].name(), "3_1*");
  EXPECT_EQ(granny.factors[1].name(), "3_1*");
  const JonesFactorisation fls = factorise_jones(double_throw * left * right);
  ASSERT_EQ(fls.factors.size(), 3u);
  // The unknot is the empty product; a non-table polynomial does not factorise.
  EXPECT_TRUE(factorise_jones(LaurentPolynomial::monomial(1, 0)).found);
  EXPECT_TRUE(factorise_jones(LaurentPolynomial::monomial(1, 0)).factors.empty());
  EXPECT_FALSE(factorise_jones(LaurentPolynomial::from_terms({{1, 1}, {3, 1}, {4, -2}, {5, 1}})).found);
}

TEST(KnotTable, MoreWrapsOfOneSenseKeepTheChirality) {
  // Twist knots [m 2] with m = 1, 3, 5 half twists are the single, double and triple throw; with
  // every crossing of one sign they must all be unstarred or all starred, which is what lets
  // "opposite" mean the same thing for 3_1 and 5_2 (docs/knots.md).
  const std::vector<std::string> names = {"3_1", "5_2", "7_2"};
  for (bool mirror : {false, true}) {
    std::vector<bool> starred;
    for (int m : {1, 3, 5}) {
      StrandWord word = rational_knot_word({m, 2});
      if (mirror) word = mirrored(word);
      const GaussCode code = gauss_code(word);
      for (int sign : code.signs) EXPECT_EQ(sign, code.signs[0]);
      const JonesFactorisation f = factorise_jones(*jones_polynomial(code));
      ASSERT_EQ(f.factors.size(), 1u);
      EXPECT_EQ(f.factors[0].knot->name, names[static_cast<std::size_t>(m / 2)]);
      starred.push_back(f.factors[0].mirror);
      // Positive crossings give the unstarred (right) chirality.
      EXPECT_EQ(f.factors[0].mirror, code.signs[0] < 0);
    }
    EXPECT_EQ(starred[0], starred[1]);
    EXPECT_EQ(starred[1], starred[2]);
  }
}

}  // namespace
}  // namespace lapknot::topology
