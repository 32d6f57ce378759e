// Prime knot table and Jones factorisation. The Jones polynomial is multiplicative under
// connected sum and the product's span is the sum of the spans, which bounds the search: a
// depth-first search over table entries in non-decreasing order, dividing exactly at each step.
#include "lapknot/topology/knot_table.hpp"

#include <algorithm>

#include "lapknot/topology/knot_diagram.hpp"
#include "lapknot/topology/knot_strands.hpp"

namespace lapknot::topology {

namespace {

std::vector<PrimeKnot> build_table() {
  const std::vector<std::pair<std::string, std::vector<int>>> rational = {
      {"3_1", {3}},          {"4_1", {2, 2}},       {"5_1", {5}},          {"5_2", {3, 2}},
      {"6_1", {4, 2}},       {"6_2", {3, 1, 2}},    {"6_3", {2, 1, 1, 2}}, {"7_1", {7}},
      {"7_2", {5, 2}},       {"7_3", {4, 3}},       {"7_4", {3, 1, 3}},    {"7_5", {3, 2, 2}},
      {"7_6", {2, 2, 1, 2}}, {"7_7", {2, 1, 1, 1, 2}},
  };
  std::vector<PrimeKnot> table;
  for (const auto& [name, conway] : rational) {
    PrimeKnot knot;
    knot.name = name;
    knot.conway = conway;
    for (int a : conway) knot.crossing_number += a;
    // A small diagram: the bracket contraction cannot run out of room.
    LaurentPolynomial jones = *jones_polynomial(gauss_code(rational_knot_word(conway)));
    if (jones.max_exponent() + jones.min_exponent() < 0) jones = jones.mirrored();
    knot.amphichiral = jones == jones.mirrored();
    knot.jones = jones;
    table.push_back(std::move(knot));
  }
  return table;
}

struct Entry {
  std::size_t table_index;
  bool mirror;
};

void search(const LaurentPolynomial& remainder, std::size_t first_entry, const std::vector<Entry>& entries,
            const std::vector<LaurentPolynomial>& polynomials, int depth_left, std::vector<Entry>& current,
            std::vector<std::vector<Entry>>& solutions) {
  if (remainder == LaurentPolynomial::monomial(1, 0)) {
    solutions.push_back(current);
    return;
  }
  if (depth_left == 0) return;
  for (std::size_t e = first_entry; e < entries.size(); ++e) {
    if (polynomials[e].span() > remainder.span()) continue;
    std::optional<LaurentPolynomial> quotient = remainder.divided_exactly(polynomials[e]);
    if (!quotient) continue;
    current.push_back(entries[e]);
    search(*quotient, e, entries, polynomials, depth_left - 1, current, solutions);
    current.pop_back();
    if (solutions.size() > 16) return;  // enough to know it is ambiguous
  }
}

}  // namespace

const std::vector<PrimeKnot>& prime_knot_table() {
  static const std::vector<PrimeKnot> table = build_table();
  return table;
}

const PrimeKnot* find_prime_knot(const std::string& name) {
  for (const PrimeKnot& k : prime_knot_table()) {
    if (k.name == name) return &k;
  }
  return nullptr;
}

std::string KnotFactor::name() const { return knot->name + (mirror ? "*" : ""); }

LaurentPolynomial KnotFactor::jones() const { return mirror ? knot->jones.mirrored() : knot->jones; }

std::string KnotFactor::chirality() const {
  if (knot->amphichiral) return "achiral";
  return mirror ? "left" : "right";
}

JonesFactorisation factorise_jones(const LaurentPolynomial& jones, int max_factors) {
  const std::vector<PrimeKnot>& table = prime_knot_table();
  std::vector<Entry> entries;
  std::vector<LaurentPolynomial> polynomials;
  for (std::size_t k = 0; k < table.size(); ++k) {
    entries.push_back({k, false});
    polynomials.push_back(table[k].jones);
    if (!table[k].amphichiral) {
      entries.push_back({k, true});
      polynomials.push_back(table[k].jones.mirrored());
    }
  }
  std::vector<Entry> current;
  std::vector<std::vector<Entry>> solutions;
  search(jones, 0, entries, polynomials, max_factors, current, solutions);
  JonesFactorisation result;
  if (solutions.empty()) return result;
  auto fewest = std::min_element(solutions.begin(), solutions.end(),
                                 [](const auto& a, const auto& b) { return a.size() < b.size(); });
  result.found = true;
  result.ambiguous = solutions.size() > 1;
  for (const Entry& e : *fewest) result.factors.push_back({&table[e.table_index], e.mirror});
  return result;
}

}  // namespace lapknot::topology
