#pragma once
// The table of prime knots up to 7 crossings and the factorisation of a Jones polynomial over it.
//
// Every entry is built here from its Conway notation (all prime knots up to 7 crossings are
// rational), so the table is computed by the same bracket code it is used with, and checked in the
// tests against published facts (determinants, the trefoil's and figure-eight's polynomials).
// Naming: the unstarred entry is the chirality whose Jones polynomial leans to positive powers of
// t (max + min exponent > 0), e.g. 3_1 is the right-handed trefoil t + t^3 - t^4; `*` marks the
// mirror. Amphichiral knots (4_1, 6_3) have one entry.
#include <string>
#include <vector>

#include "lapknot/topology/knot_polynomial.hpp"

namespace lapknot::topology {

struct PrimeKnot {
  std::string name;               // Rolfsen name, "5_2"
  int crossing_number = 0;
  std::vector<int> conway;        // Conway notation of the rational knot
  LaurentPolynomial jones;        // of the unstarred (positive-leaning) chirality
  bool amphichiral = false;       // equal to its mirror image
};

const std::vector<PrimeKnot>& prime_knot_table();
const PrimeKnot* find_prime_knot(const std::string& name);

struct KnotFactor {
  const PrimeKnot* knot = nullptr;
  bool mirror = false;  // the `*` chirality
  std::string name() const;         // "3_1" or "3_1*"
  LaurentPolynomial jones() const;  // of this chirality
  std::string chirality() const;    // "right", "left" or "achiral" (see the naming rule above)
};

struct JonesFactorisation {
  bool found = false;
  std::vector<KnotFactor> factors;  // sorted by table order, unstarred first; empty for the unknot
  // More than one multiset of table knots has this polynomial (the fewest factors are reported).
  bool ambiguous = false;
};

// All ways to write `jones` as a product of table polynomials with at most max_factors factors.
JonesFactorisation factorise_jones(const LaurentPolynomial& jones, int max_factors = 6);

}  // namespace lapknot::topology
