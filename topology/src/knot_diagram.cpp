// Gauss-code simplification and the Kauffman bracket.
//
// The bracket is a state sum over 2^n smoothings, but it need not be enumerated: crossings are
// contracted one at a time (next: the crossing with most arc ends already open), and the partial
// result is a map from "how the open arc ends are paired up" to a polynomial in A. Closed loops are
// absorbed as factors d = -A^2 - A^-2 on the spot. The map stays small when the order keeps the
// boundary short, which it does for knots tied along a thread (a chain of small tangles); a cap on
// its size turns a pathological diagram into a clear "too complex" answer instead of a hang.
#include "lapknot/topology/knot_diagram.hpp"

#include <algorithm>
#include <array>
#include <map>

#include "lapknot/common/error.hpp"

namespace lapknot::topology {

int writhe(const GaussCode& code) {
  int total = 0;
  for (const GaussEvent& e : code.events) {
    if (e.over) total += code.signs[static_cast<std::size_t>(e.crossing)];
  }
  return total;
}

namespace {

// Drops the events at the given indices.
void erase_events(std::vector<GaussEvent>& events, std::array<std::size_t, 4> indices, std::size_t count) {
  std::sort(indices.begin(), indices.begin() + static_cast<long>(count));
  for (std::size_t k = count; k-- > 0;) events.erase(events.begin() + static_cast<long>(indices[k]));
}

// One Reidemeister I or II move, if any applies.
bool apply_one_move(GaussCode& code, std::vector<std::array<std::size_t, 2>>& position) {
  std::vector<GaussEvent>& ev = code.events;
  const std::size_t m = ev.size();
  if (m == 0) return false;
  for (std::size_t k = 0; k < m; ++k) {
    position[static_cast<std::size_t>(ev[k].crossing)][ev[k].over ? 1 : 0] = k;
  }
  for (std::size_t k = 0; k < m; ++k) {
    const std::size_t next = (k + 1) % m;
    if (ev[k].crossing == ev[next].crossing) {
      erase_events(ev, {k, next, 0, 0}, 2);
      return true;
    }
  }
  for (std::size_t k = 0; k < m; ++k) {
    const std::size_t next = (k + 1) % m;
    const GaussEvent a = ev[k];
    const GaussEvent b = ev[next];
    if (a.over != b.over) continue;
    if (code.signs[static_cast<std::size_t>(a.crossing)] == code.signs[static_cast<std::size_t>(b.crossing)]) continue;
    const std::size_t other_a = position[static_cast<std::size_t>(a.crossing)][a.over ? 0 : 1];
    const std::size_t other_b = position[static_cast<std::size_t>(b.crossing)][b.over ? 0 : 1];
    if ((other_a + 1) % m == other_b || (other_b + 1) % m == other_a) {
      erase_events(ev, {k, next, other_a, other_b}, 4);
      return true;
    }
  }
  return false;
}

}  // namespace

GaussCode simplified(GaussCode code, std::vector<int>* kept) {
  std::vector<std::array<std::size_t, 2>> position(code.signs.size());
  while (apply_one_move(code, position)) {
  }
  // Renumber the surviving crossings in order of first appearance.
  std::vector<int> renumber(code.signs.size(), -1);
  if (kept) kept->clear();
  GaussCode out;
  out.events.reserve(code.events.size());
  for (const GaussEvent& e : code.events) {
    int& id = renumber[static_cast<std::size_t>(e.crossing)];
    if (id < 0) {
      id = static_cast<int>(out.signs.size());
      out.signs.push_back(code.signs[static_cast<std::size_t>(e.crossing)]);
      if (kept) kept->push_back(e.crossing);
    }
    out.events.push_back({id, e.over});
  }
  return out;
}

bool has_monotone_base_point(const GaussCode& code) {
  const int m = static_cast<int>(code.events.size());
  if (m == 0) return true;
  std::vector<std::array<int, 2>> at(code.signs.size(), {-1, -1});  // [under event, over event]
  for (int k = 0; k < m; ++k) {
    const GaussEvent& e = code.events[static_cast<std::size_t>(k)];
    at[static_cast<std::size_t>(e.crossing)][e.over ? 1 : 0] = k;
  }
  // Starting just before event b, crossing c is met over-first iff b lies in the cyclic interval
  // (under, over]. Count, per base point, how many crossings are met over-first (or under-first).
  for (int first : {1, 0}) {
    std::vector<int> difference(static_cast<std::size_t>(m) + 1, 0);
    int crossings = 0;
    for (const auto& events : at) {
      if (events[0] < 0) continue;
      ++crossings;
      const int from = (events[1 - first] + 1) % m;  // first base point after the other event
      const int to = events[first];                  // last base point: the wanted event itself
      if (from <= to) {
        difference[static_cast<std::size_t>(from)] += 1;
        difference[static_cast<std::size_t>(to) + 1] -= 1;
      } else {
        difference[static_cast<std::size_t>(from)] += 1;
        difference[static_cast<std::size_t>(m)] -= 1;
        difference[0] += 1;
        difference[static_cast<std::size_t>(to) + 1] -= 1;
      }
    }
    int running = 0;
    for (int b = 0; b < m; ++b) {
      running += difference[static_cast<std::size_t>(b)];
      if (running == crossings) return true;
    }
  }
  return false;
}

namespace {

// A crossing as four arc labels, counter-clockwise starting at the incoming under-arc (the
// planar-diagram convention). Arc k runs from event k to event k+1 of the Gauss code.
struct PlanarCrossing {
  std::array<int, 4> arcs{};
};

std::vector<PlanarCrossing> planar_crossings(const GaussCode& code) {
  const int m = static_cast<int>(code.events.size());
  std::vector<std::array<int, 2>> at(code.signs.size());  // [under event, over event]
  for (int k = 0; k < m; ++k) at[static_cast<std::size_t>(code.events[static_cast<std::size_t>(k)].crossing)][code.events[static_cast<std::size_t>(k)].over ? 1 : 0] = k;
  std::vector<PlanarCrossing> out(code.signs.size());
  for (std::size_t c = 0; c < code.signs.size(); ++c) {
    const int under_in = (at[c][0] - 1 + m) % m;
    const int under_out = at[c][0];
    const int over_in = (at[c][1] - 1 + m) % m;
    const int over_out = at[c][1];
    // Going counter-clockwise from the incoming under-arc one meets the outgoing over-arc first at
    // a right-handed crossing and the incoming over-arc first at a left-handed one.
    out[c].arcs = code.signs[c] > 0 ? std::array<int, 4>{under_in, over_out, under_out, over_in}
                                    : std::array<int, 4>{under_in, over_in, under_out, over_out};
  }
  return out;
}

using Boundary = std::vector<int>;  // sorted (low, high) pairs of open arc labels, flattened
using Smoothing = std::array<std::array<int, 2>, 2>;  // the two pairs of a crossing's arcs it joins
using StateSum = std::map<Boundary, LaurentPolynomial>;

// Next in the greedy order: the crossing that closes the most open ends keeps the boundary short.
std::size_t next_crossing(const std::vector<PlanarCrossing>& crossings, const std::vector<bool>& done,
                          const std::vector<int>& open_count) {
  std::size_t best = crossings.size();
  int best_shared = -1;
  for (std::size_t c = 0; c < crossings.size(); ++c) {
    if (done[c]) continue;
    int shared = 0;
    for (int arc : crossings[c].arcs) shared += open_count[static_cast<std::size_t>(arc)];
    if (shared > best_shared) {
      best_shared = shared;
      best = c;
    }
  }
  return best;
}

// Joins the arcs of one smoothing onto the paths of a boundary (partner: for each open label the
// other end of its path, -1 elsewhere); returns the loops it closes.
int join_smoothing(const Boundary& boundary, const Smoothing& smoothing, std::vector<int>& partner) {
  for (std::size_t k = 0; k < boundary.size(); k += 2) {
    partner[static_cast<std::size_t>(boundary[k])] = boundary[k + 1];
    partner[static_cast<std::size_t>(boundary[k + 1])] = boundary[k];
  }
  int loops = 0;
  for (const auto& pair : smoothing) {
    const int a = pair[0];
    const int b = pair[1];
    if (a == b) {  // an arc from this crossing back to itself closes on the spot
      ++loops;
      continue;
    }
    const int pa = partner[static_cast<std::size_t>(a)];
    const int pb = partner[static_cast<std::size_t>(b)];
    if (pa == b) {
      ++loops;
      partner[static_cast<std::size_t>(a)] = partner[static_cast<std::size_t>(b)] = -1;
      continue;
    }
    const int end_a = pa >= 0 ? pa : a;
    const int end_b = pb >= 0 ? pb : b;
    if (pa >= 0) partner[static_cast<std::size_t>(a)] = -1;
    if (pb >= 0) partner[static_cast<std::size_t>(b)] = -1;
    partner[static_cast<std::size_t>(end_a)] = end_b;
    partner[static_cast<std::size_t>(end_b)] = end_a;
  }
  return loops;
}

// The boundary the joined paths leave open (from the old boundary and the crossing's arcs x),
// sorted so equal pairings give equal keys; clears partner for the next smoothing.
Boundary joined_boundary(const Boundary& boundary, const std::array<int, 4>& x, std::vector<int>& partner) {
  Boundary key;
  auto collect = [&](int label) {
    const int p = partner[static_cast<std::size_t>(label)];
    if (p > label) {
      key.push_back(label);
      key.push_back(p);
    }
  };
  for (int label : boundary) collect(label);
  for (int label : x) collect(label);
  for (int label : boundary) partner[static_cast<std::size_t>(label)] = -1;
  for (int label : x) partner[static_cast<std::size_t>(label)] = -1;
  // Sort pairs by their low label so equal pairings give equal keys.
  std::vector<std::array<int, 2>> pairs;
  for (std::size_t k = 0; k < key.size(); k += 2) pairs.push_back({key[k], key[k + 1]});
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  key.clear();
  for (const auto& p : pairs) {
    key.push_back(p[0]);
    key.push_back(p[1]);
  }
  return key;
}

// Contracts one crossing into the state sum: each state splits into its A- and B-smoothing,
// weighted A and A^-1, times d for every loop closed.
StateSum contract_crossing(const StateSum& states, const std::array<int, 4>& x, const LaurentPolynomial& loop_factor,
                           std::vector<int>& partner) {
  // A-smoothing joins (a,b),(c,d); B-smoothing joins (a,d),(b,c).
  const std::array<Smoothing, 2> smoothings{{{{{x[0], x[1]}, {x[2], x[3]}}}, {{{x[0], x[3]}, {x[1], x[2]}}}}};
  StateSum next;
  for (const auto& [boundary, weight] : states) {
    for (int s = 0; s < 2; ++s) {
      const int loops = join_smoothing(boundary, smoothings[static_cast<std::size_t>(s)], partner);
      const Boundary key = joined_boundary(boundary, x, partner);
      LaurentPolynomial term = weight.shifted(s == 0 ? 1 : -1);
      for (int l = 0; l < loops; ++l) term = term * loop_factor;
      next[key] += term;
    }
  }
  return next;
}

}  // namespace

std::optional<LaurentPolynomial> kauffman_bracket(const GaussCode& code, const JonesOptions& options) {
  if (code.events.empty()) return LaurentPolynomial::monomial(1, 0);
  const std::vector<PlanarCrossing> crossings = planar_crossings(code);
  const std::size_t arc_count = code.events.size();
  const LaurentPolynomial loop_factor = LaurentPolynomial::from_terms({{2, -1}, {-2, -1}});  // d

  StateSum states{{Boundary{}, LaurentPolynomial::monomial(1, 0)}};
  std::vector<int> partner(arc_count, -1);  // scratch: the other open end of the path through a label
  std::vector<int> open_count(arc_count, 0);
  std::vector<bool> done(crossings.size(), false);
  for (std::size_t step = 0; step < crossings.size(); ++step) {
    const std::size_t best = next_crossing(crossings, done, open_count);
    done[best] = true;
    const std::array<int, 4>& x = crossings[best].arcs;
    for (int arc : x) open_count[static_cast<std::size_t>(arc)] ^= 1;
    states = contract_crossing(states, x, loop_factor, partner);
    if (states.size() > options.max_boundary_states) return std::nullopt;
  }
  LAPKNOT_ASSERT(states.size() == 1 && states.begin()->first.empty(),
                 "the state sum ends with one state and no open boundary");
  // Every full state has at least one loop; <O> = 1 means dividing one factor d back out.
  std::optional<LaurentPolynomial> bracket = states.begin()->second.divided_exactly(loop_factor);
  LAPKNOT_ASSERT(bracket.has_value(), "every full state has a loop, so the bracket divides by d");
  return bracket;
}

std::optional<LaurentPolynomial> jones_polynomial(const GaussCode& code, const JonesOptions& options) {
  std::optional<LaurentPolynomial> bracket = kauffman_bracket(code, options);
  if (!bracket) return std::nullopt;
  const int w = writhe(code);
  const LaurentPolynomial normalised = bracket->shifted(-3 * w) * LaurentPolynomial::monomial(w % 2 == 0 ? 1 : -1, 0);
  // A planar diagram's normalised bracket has only exponents that are multiples of 4. A code that
  // no planar curve draws (a virtual knot: e.g. a tracker whose crossings were matched across a
  // frame where the thread's projection changed) can have others, and no Jones polynomial.
  for (const auto& [exponent, coefficient] : normalised.terms()) {
    if (exponent % 4 != 0) return std::nullopt;
  }
  // A = t^(-1/4): exponent e of A becomes -e/4 of t.
  return normalised.mirrored().exponents_divided(4);
}

}  // namespace lapknot::topology
