// Laurent polynomial arithmetic.
#include "lapknot/topology/knot_polynomial.hpp"
#include "lapknot/common/error.hpp"

#include <gtest/gtest.h>

namespace lapknot::topology {
namespace {

using P = LaurentPolynomial;

TEST(KnotPolynomial, ArithmeticAndTrimming) {
  const P a = P::from_terms({{-1, 2}, {0, 1}, {3, -1}});
  const P b = P::from_terms({{1, 1}, {0, -1}});
  EXPECT_EQ(a.min_exponent(), -1);
  EXPECT_EQ(a.max_exponent(), 3);
  EXPECT_EQ(a.span(), 4);
  EXPECT_EQ(a.coefficient(0), 1);
  EXPECT_EQ(a.coefficient(7), 0);
  EXPECT_TRUE((a - a).is_zero());
  EXPECT_EQ(a - a, P{});
  // (t - 1)(t + 1) = t^2 - 1: the middle terms cancel and no stray zeros remain.
  EXPECT_EQ(b * P::from_terms({{1, 1}, {0, 1}}), P::from_terms({{2, 1}, {0, -1}}));
  EXPECT_EQ((a * b).evaluate(1), a.evaluate(1) * b.evaluate(1));
  EXPECT_EQ((a * b).evaluate(-1), a.evaluate(-1) * b.evaluate(-1));
  // Cancelling the top term trims the degree.
  EXPECT_EQ((a + P::monomial(1, 3)).max_exponent(), 0);
}

TEST(KnotPolynomial, MirrorShiftAndExponentDivision) {
  const P trefoil = P::from_terms({{1, 1}, {3, 1}, {4, -1}});
  EXPECT_EQ(trefoil.mirrored(), P::from_terms({{-1, 1}, {-3, 1}, {-4, -1}}));
  EXPECT_EQ(trefoil.mirrored().mirrored(), trefoil);
  EXPECT_EQ(trefoil.shifted(2).min_exponent(), 3);
  EXPECT_EQ(P::from_terms({{-8, 3}, {4, 1}}).exponents_divided(4), P::from_terms({{-2, 3}, {1, 1}}));
}

TEST(KnotPolynomial, ExactDivision) {
  const P x = P::from_terms({{-2, 1}, {0, -3}, {5, 2}});
  const P y = P::from_terms({{1, -1}, {2, 1}, {-1, 1}});
  const auto q = (x * y).divided_exactly(y);
  ASSERT_TRUE(q.has_value());
  EXPECT_EQ(*q, x);
  EXPECT_FALSE((x * y + P::monomial(1, 0)).divided_exactly(y).has_value());
  EXPECT_FALSE(x.divided_exactly(P{}).has_value());
  EXPECT_FALSE(P::monomial(1, 0).divided_exactly(y).has_value());  // smaller span
  // Non-unit leading coefficients: 2t + 2 = 2 (t + 1), but t + 2 is not divisible by 2.
  EXPECT_EQ(*P::from_terms({{1, 2}, {0, 2}}).divided_exactly(P::monomial(2, 0)), P::from_terms({{1, 1}, {0, 1}}));
  EXPECT_FALSE(P::from_terms({{1, 1}, {0, 2}}).divided_exactly(P::monomial(2, 0)).has_value());
}

TEST(KnotPolynomial, TextAndDerivatives) {
  EXPECT_EQ(P::from_terms({{1, 1}, {3, 1}, {4, -1}}).to_text(), "t + t^3 - t^4");
  EXPECT_EQ(P::from_terms({{-2, -1}, {0, 2}}).to_text("A"), "-A^-2 + 2");
  EXPECT_EQ(P{}.to_text(), "0");
  EXPECT_EQ(P::monomial(1, 0).to_text(), "1");
  // d^2/dt^2 (t^3 - 2 t^-1) = 6t - 4t^-3, at t = 1: 2.
  EXPECT_EQ(P::from_terms({{3, 1}, {-1, -2}}).second_derivative_at_one(), 2);
}

TEST(KnotPolynomial, BrokenPreconditionsAreBugErrors) {
  const P a = P::from_terms({{-1, 2}, {2, 1}});
  EXPECT_THROW(a.evaluate(2), BugError);           // t^-1 is no integer at t = 2
  EXPECT_EQ(a.evaluate(1), 3);
  EXPECT_THROW(a.exponents_divided(2), BugError);  // -1 is odd
  EXPECT_THROW(a.exponents_divided(0), BugError);
}

}  // namespace
}  // namespace lapknot::topology
