#pragma once
// A knot diagram as a signed Gauss code: the crossings met along the closed curve, each passed
// once over and once under, plus the sign of every crossing. It is the meeting point of the two
// ways lapknot makes diagrams (projecting a thread, and writing down braid/plat words) and the
// input of simplification (Reidemeister I and II) and of the Jones polynomial.
#include <cstddef>
#include <optional>
#include <vector>

#include "lapknot/topology/knot_polynomial.hpp"

namespace lapknot::topology {

struct GaussEvent {
  int crossing = 0;   // index into GaussCode::signs
  bool over = false;  // the curve passes over (true) or under (false) here
};

struct GaussCode {
  std::vector<GaussEvent> events;  // in order along the closed, oriented curve
  std::vector<int> signs;          // signs[c] is +1 or -1 (right-handed crossing = +1)
  int crossing_count() const { return static_cast<int>(events.size() / 2); }
};

// Sum of the signs of the crossings that occur in the code.
int writhe(const GaussCode& code);

// Removes kinks (Reidemeister I: a crossing met twice in a row) and bigons (Reidemeister II: two
// crossings passed over-over in a row by one strand and under-under in a row by another) until
// none is left; crossings are renumbered 0..k-1. Never increases the crossing count. With
// `kept`, (*kept)[k] is the crossing of `code` that became crossing k.
GaussCode simplified(GaussCode code, std::vector<int>* kept = nullptr);

// True when, from some base point, the curve meets every crossing first on its over-strand (or
// every crossing first on its under-strand): such a diagram is an unknot, whatever its size. It
// certifies in O(n) the tangled-but-unknotted threads that Reidemeister I/II cannot reduce.
bool has_monotone_base_point(const GaussCode& code);

struct JonesOptions {
  // The bracket is contracted crossing by crossing, keeping one partial sum per way of pairing the
  // open arc ends (the "boundary"); a diagram whose boundary grows past this many pairings is
  // reported as too complex instead of being ground through.
  std::size_t max_boundary_states = 1u << 15;
};

// Jones polynomial V(t) of the diagram's knot, from the Kauffman bracket:
// V(t) = (-A^3)^(-writhe) <D> at A = t^(-1/4). nullopt when the diagram is too complex, or when the
// code is not one of a planar diagram (its bracket then has powers of t that are not whole).
std::optional<LaurentPolynomial> jones_polynomial(const GaussCode& code, const JonesOptions& options = {});

// The Kauffman bracket <D> in A, normalised so that the crossing-free circle has <O> = 1.
std::optional<LaurentPolynomial> kauffman_bracket(const GaussCode& code, const JonesOptions& options = {});

}  // namespace lapknot::topology
