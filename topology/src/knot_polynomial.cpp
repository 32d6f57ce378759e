#include "lapknot/topology/knot_polynomial.hpp"

#include <algorithm>
#include <map>

#include "lapknot/common/error.hpp"

namespace lapknot::topology {

LaurentPolynomial LaurentPolynomial::monomial(std::int64_t coefficient, int exponent) {
  LaurentPolynomial p;
  if (coefficient != 0) {
    p.lowest_exponent_ = exponent;
    p.coefficients_ = {coefficient};
  }
  return p;
}

LaurentPolynomial LaurentPolynomial::from_terms(const std::vector<std::pair<int, std::int64_t>>& terms) {
  LaurentPolynomial sum;
  for (const auto& [exponent, coefficient] : terms) sum += monomial(coefficient, exponent);
  return sum;
}

std::int64_t LaurentPolynomial::coefficient(int exponent) const {
  if (is_zero() || exponent < lowest_exponent_ || exponent > max_exponent()) return 0;
  return coefficients_[static_cast<std::size_t>(exponent - lowest_exponent_)];
}

std::vector<std::pair<int, std::int64_t>> LaurentPolynomial::terms() const {
  std::vector<std::pair<int, std::int64_t>> out;
  for (std::size_t k = 0; k < coefficients_.size(); ++k) {
    if (coefficients_[k] != 0) out.emplace_back(lowest_exponent_ + static_cast<int>(k), coefficients_[k]);
  }
  return out;
}

void LaurentPolynomial::trim() {
  std::size_t first = 0;
  while (first < coefficients_.size() && coefficients_[first] == 0) ++first;
  if (first == coefficients_.size()) {
    coefficients_.clear();
    lowest_exponent_ = 0;
    return;
  }
  std::size_t last = coefficients_.size();
  while (coefficients_[last - 1] == 0) --last;
  coefficients_ = std::vector<std::int64_t>(coefficients_.begin() + static_cast<long>(first),
                                            coefficients_.begin() + static_cast<long>(last));
  lowest_exponent_ += static_cast<int>(first);
}

LaurentPolynomial& LaurentPolynomial::operator+=(const LaurentPolynomial& other) {
  if (other.is_zero()) return *this;
  if (is_zero()) return *this = other;
  const int low = std::min(lowest_exponent_, other.lowest_exponent_);
  const int high = std::max(max_exponent(), other.max_exponent());
  std::vector<std::int64_t> sum(static_cast<std::size_t>(high - low + 1), 0);
  for (std::size_t k = 0; k < coefficients_.size(); ++k) sum[k + static_cast<std::size_t>(lowest_exponent_ - low)] += coefficients_[k];
  for (std::size_t k = 0; k < other.coefficients_.size(); ++k) {
    sum[k + static_cast<std::size_t>(other.lowest_exponent_ - low)] += other.coefficients_[k];
  }
  lowest_exponent_ = low;
  coefficients_ = std::move(sum);
  trim();
  return *this;
}

LaurentPolynomial LaurentPolynomial::operator+(const LaurentPolynomial& other) const {
  LaurentPolynomial sum = *this;
  sum += other;
  return sum;
}

LaurentPolynomial LaurentPolynomial::operator-(const LaurentPolynomial& other) const {
  return *this + other * monomial(-1, 0);
}

LaurentPolynomial LaurentPolynomial::operator*(const LaurentPolynomial& other) const {
  if (is_zero() || other.is_zero()) return {};
  LaurentPolynomial product;
  product.lowest_exponent_ = lowest_exponent_ + other.lowest_exponent_;
  product.coefficients_.assign(coefficients_.size() + other.coefficients_.size() - 1, 0);
  for (std::size_t a = 0; a < coefficients_.size(); ++a) {
    for (std::size_t b = 0; b < other.coefficients_.size(); ++b) product.coefficients_[a + b] += coefficients_[a] * other.coefficients_[b];
  }
  product.trim();
  return product;
}

LaurentPolynomial LaurentPolynomial::mirrored() const {
  LaurentPolynomial m;
  if (is_zero()) return m;
  m.lowest_exponent_ = -max_exponent();
  m.coefficients_.assign(coefficients_.rbegin(), coefficients_.rend());
  return m;
}

LaurentPolynomial LaurentPolynomial::shifted(int by) const {
  LaurentPolynomial s = *this;
  if (!s.is_zero()) s.lowest_exponent_ += by;
  return s;
}

LaurentPolynomial LaurentPolynomial::exponents_divided(int divisor) const {
  LaurentPolynomial out;
  for (const auto& [exponent, coefficient] : terms()) {
    LAPKNOT_DEMAND(divisor != 0 && exponent % divisor == 0,
                   "exponents_divided: every exponent must be a multiple of the divisor");
    out += monomial(coefficient, exponent / divisor);
  }
  return out;
}

std::optional<LaurentPolynomial> LaurentPolynomial::divided_exactly(const LaurentPolynomial& divisor) const {
  if (divisor.is_zero()) return std::nullopt;
  if (is_zero()) return LaurentPolynomial{};
  if (span() < divisor.span()) return std::nullopt;
  // Long division from the top term down; the remainder must vanish.
  std::vector<std::int64_t> remainder = coefficients_;
  const std::vector<std::int64_t>& d = divisor.coefficients_;
  const std::size_t quotient_size = remainder.size() - d.size() + 1;
  std::vector<std::int64_t> quotient(quotient_size, 0);
  for (std::size_t step = quotient_size; step-- > 0;) {
    const std::int64_t top = remainder[step + d.size() - 1];
    if (top % d.back() != 0) return std::nullopt;
    const std::int64_t q = top / d.back();
    quotient[step] = q;
    if (q == 0) continue;
    for (std::size_t k = 0; k < d.size(); ++k) remainder[step + k] -= q * d[k];
  }
  if (std::any_of(remainder.begin(), remainder.end(), [](std::int64_t c) { return c != 0; })) return std::nullopt;
  LaurentPolynomial q;
  q.lowest_exponent_ = lowest_exponent_ - divisor.lowest_exponent_;
  q.coefficients_ = std::move(quotient);
  q.trim();
  return q;
}

std::int64_t LaurentPolynomial::evaluate(std::int64_t x) const {
  LAPKNOT_DEMAND(x == 1 || x == -1 || min_exponent() >= 0,
                 "evaluate: a negative exponent is an integer only at x = 1 or -1");
  std::int64_t sum = 0;
  for (const auto& [exponent, coefficient] : terms()) {
    std::int64_t power = 1;
    const int magnitude = exponent < 0 ? -exponent : exponent;
    for (int k = 0; k < magnitude; ++k) power *= x;  // x = +-1 makes 1/x = x
    sum += coefficient * power;
  }
  return sum;
}

std::int64_t LaurentPolynomial::second_derivative_at_one() const {
  std::int64_t sum = 0;
  for (const auto& [exponent, coefficient] : terms()) sum += coefficient * exponent * (exponent - 1);
  return sum;
}

std::string LaurentPolynomial::to_text(std::string_view variable) const {
  if (is_zero()) return "0";
  std::string text;
  for (const auto& [exponent, coefficient] : terms()) {
    const std::int64_t magnitude = coefficient < 0 ? -coefficient : coefficient;
    if (text.empty()) {
      if (coefficient < 0) text += "-";
    } else {
      text += coefficient < 0 ? " - " : " + ";
    }
    if (exponent == 0) {
      text += std::to_string(magnitude);
      continue;
    }
    if (magnitude != 1) text += std::to_string(magnitude);
    text += variable;
    if (exponent != 1) {
      text += '^';
      text += std::to_string(exponent);
    }
  }
  return text;
}

}  // namespace lapknot::topology
