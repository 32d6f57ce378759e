#pragma once
// Laurent polynomials with integer coefficients: the Kauffman bracket (in A) and the Jones
// polynomial (in t) are both of this kind. Stored dense from the lowest exponent, always trimmed,
// so two equal polynomials compare equal and the zero polynomial has no coefficients.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace lapknot::topology {

class LaurentPolynomial {
 public:
  LaurentPolynomial() = default;  // the zero polynomial
  static LaurentPolynomial monomial(std::int64_t coefficient, int exponent);
  // terms: (exponent, coefficient) pairs, repeated exponents are summed.
  static LaurentPolynomial from_terms(const std::vector<std::pair<int, std::int64_t>>& terms);

  bool is_zero() const { return coefficients_.empty(); }
  int min_exponent() const { return lowest_exponent_; }
  int max_exponent() const { return lowest_exponent_ + static_cast<int>(coefficients_.size()) - 1; }
  int span() const { return is_zero() ? 0 : max_exponent() - min_exponent(); }
  std::int64_t coefficient(int exponent) const;
  std::vector<std::pair<int, std::int64_t>> terms() const;  // non-zero terms, ascending exponent

  LaurentPolynomial operator+(const LaurentPolynomial& other) const;
  LaurentPolynomial operator-(const LaurentPolynomial& other) const;
  LaurentPolynomial operator*(const LaurentPolynomial& other) const;
  LaurentPolynomial& operator+=(const LaurentPolynomial& other);
  bool operator==(const LaurentPolynomial& other) const = default;

  LaurentPolynomial mirrored() const;           // x -> 1/x
  LaurentPolynomial shifted(int by) const;      // times x^by
  // Every exponent divided by `divisor` (they must all be multiples of it): A -> t substitutions.
  LaurentPolynomial exponents_divided(int divisor) const;
  // The quotient when `divisor` divides this polynomial exactly, otherwise nullopt.
  std::optional<LaurentPolynomial> divided_exactly(const LaurentPolynomial& divisor) const;
  std::int64_t evaluate(std::int64_t x) const;  // x must be +-1 for negative exponents
  // Second derivative at x = 1 (finite sum, exact): used for the Vassiliev invariant v2.
  std::int64_t second_derivative_at_one() const;

  // "t + t^3 - t^4", "1", "-t^-2 + 2"; "0" for zero.
  std::string to_text(std::string_view variable = "t") const;

 private:
  void trim();
  int lowest_exponent_ = 0;
  std::vector<std::int64_t> coefficients_;  // coefficients_[k] multiplies x^(lowest_exponent_ + k)
};

}  // namespace lapknot::topology
