// Braid and plat words: tracing, links rejected, and the polyline matching the exact diagram.
#include "lapknot/topology/knot_strands.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "lapknot/topology/knot_projection.hpp"
#include "lapknot/topology/knot_samples.hpp"
#include "lapknot/topology/knot_table.hpp"

namespace lapknot::topology {
namespace {

TEST(KnotStrands, EveryCrossingIsMetOnceOverAndOnceUnder) {
  for (const PrimeKnot& k : prime_knot_table()) {
    const GaussCode code = gauss_code(rational_knot_word(k.conway));
    ASSERT_EQ(code.crossing_count(), k.crossing_number) << k.name;
    std::vector<int> over(code.signs.size(), 0), under(code.signs.size(), 0);
    for (const GaussEvent& e : code.events) ++(e.over ? over : under)[static_cast<std::size_t>(e.crossing)];
    for (std::size_t c = 0; c < code.signs.size(); ++c) {
      EXPECT_EQ(over[c], 1);
      EXPECT_EQ(under[c], 1);
    }
  }
}

TEST(KnotStrands, LinksAndBadLettersAreRejected) {
  EXPECT_THROW(gauss_code({2, {1, 1}, StrandClosure::braid}), std::invalid_argument);  // Hopf link
  EXPECT_THROW(gauss_code({3, {1, 1, 1}, StrandClosure::braid}), std::invalid_argument);  // a trefoil and a circle
  EXPECT_THROW(gauss_code({2, {2}, StrandClosure::braid}), std::invalid_argument);
  EXPECT_THROW(gauss_code({3, {1}, StrandClosure::plat}), std::invalid_argument);
}

TEST(KnotStrands, ProjectedPolylineHasTheExactDiagramsJones) {
  // The polyline seen along a slightly tilted z axis (its drawing plane) must give the same
  // crossings as the exact word, so the projection's crossing signs and over/under are checked.
  const Eigen::Vector3d near_z(0.013, 0.007, 1.0);
  for (const PrimeKnot& k : prime_knot_table()) {
    for (const StrandWord& word : {rational_knot_word(k.conway), mirrored(rational_knot_word(k.conway))}) {
      const GaussCode exact = gauss_code(word);
      const auto thread = opened_at_hull(strand_polyline(word, 5));
      const ThreadProjection seen = project_thread(thread, {}, near_z);
      EXPECT_EQ(writhe(seen.code), writhe(exact)) << k.name;
      EXPECT_EQ(*jones_polynomial(simplified(seen.code)), *jones_polynomial(exact)) << k.name;
    }
  }
}

TEST(KnotStrands, PolylineHasNoRepeatedPoints) {
  const auto curve = strand_polyline({3, {1, -2, 1, -2}, StrandClosure::braid}, 4);
  for (std::size_t i = 0; i < curve.size(); ++i) {
    EXPECT_GT((curve[i] - curve[(i + 1) % curve.size()]).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace lapknot::topology
