// Identification of synthetic threads: torus knots, table knots in random orientations, surgical
// knots tied along a line (mirrored, noisy, rotated, coarse and fine, loose and tight) and tangled
// unknots. The expected answers come from how each curve is built, never from the classifier.
#include "lapknot/topology/knot_classify.hpp"

#include <gtest/gtest.h>


#include "knot_test_support.hpp"
#include "lapknot/topology/knot_samples.hpp"
#include "lapknot/topology/knot_strands.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::topology {
namespace {

using testing::factor_names;
using Names = std::vector<std::string>;

std::vector<Eigen::Vector3d> right_throw() { return torus_knot(2, 3, 60); }
std::vector<Eigen::Vector3d> left_throw() { return mirror_image(right_throw()); }
// Twist knots [m 2] drawn with negative crossings; mirrored they are right-hand multiple throws.
std::vector<Eigen::Vector3d> double_throw(bool right) {
  auto curve = strand_polyline(rational_knot_word({3, 2}), 5);
  return right ? mirror_image(curve) : curve;
}

TEST(KnotClassify, TorusKnots) {
  const KnotReport right = classify_knot(opened_at_hull(torus_knot(2, 3, 60)));
  EXPECT_EQ(to_string(right.type), "overhand");
  EXPECT_EQ(factor_names(right), Names{"3_1"});
  ASSERT_EQ(right.factors.size(), 1u);
  EXPECT_EQ(right.factors[0].chirality, "right");
  EXPECT_EQ(right.crossings, 3);
  EXPECT_EQ(right.writhe, 3);  // a reduced trefoil diagram has all three crossings of its hand
  EXPECT_EQ(right.jones_text, "t + t^3 - t^4");
  EXPECT_EQ(right.determinant, 3);
  EXPECT_EQ(right.vassiliev_v2, 1);

  const KnotReport left = classify_knot(opened_at_hull(mirror_image(torus_knot(2, 3, 60))));
  EXPECT_EQ(factor_names(left), Names{"3_1*"});
  EXPECT_EQ(left.factors[0].chirality, "left");
  EXPECT_EQ(left.writhe, -3);

  EXPECT_EQ(factor_names(classify_knot(opened_at_hull(torus_knot(2, 5, 100)))), Names{"5_1"});
  EXPECT_EQ(factor_names(classify_knot(opened_at_hull(torus_knot(2, 7, 140)))), Names{"7_1"});
  EXPECT_EQ(factor_names(classify_knot(opened_at_hull(mirror_image(torus_knot(2, 7, 140))))), Names{"7_1*"});
  // T(3,4) is 8_19, beyond the table: a knot, but not identified. Its Jones is t^3 + t^5 - t^8.
  const KnotReport t34 = classify_knot(opened_at_hull(torus_knot(3, 4, 150)));
  EXPECT_EQ(to_string(t34.type), "other");
  EXPECT_FALSE(t34.identified);
  EXPECT_EQ(t34.jones, LaurentPolynomial::from_terms({{3, 1}, {5, 1}, {8, -1}}));
}

TEST(KnotClassify, EveryTableKnotInRandomOrientations) {
  std::uint32_t seed = 1;
  for (const PrimeKnot& knot : prime_knot_table()) {
    for (bool mirror : {false, true}) {
      const StrandWord word = rational_knot_word(knot.conway);
      // The 4-plat words draw the negative-leaning chirality of chiral knots (see knot_table.cpp).
      const LaurentPolynomial exact = *jones_polynomial(gauss_code(mirror ? mirrored(word) : word));
      const std::string expected = knot.name + (exact == knot.jones || knot.amphichiral ? "" : "*");
      const auto curve = strand_polyline(mirror ? mirrored(word) : word, 5);
      for (int trial = 0; trial < 3; ++trial) {
        const auto thread = testing::transformed(opened_at_hull(curve), testing::random_rotation(seed++), 0.01);
        const KnotReport report = classify_knot(thread);
        EXPECT_EQ(factor_names(report), Names{expected}) << knot.name << " mirror " << mirror << " trial " << trial;
        EXPECT_EQ(report.jones, exact) << knot.name;
      }
    }
  }
}

struct SurgicalCase {
  std::string type;
  std::vector<std::vector<Eigen::Vector3d>> throws;
  Names factors;
};

std::vector<SurgicalCase> surgical_cases() {
  return {
      {"overhand", {right_throw()}, {"3_1"}},
      {"overhand", {left_throw()}, {"3_1*"}},
      {"square", {right_throw(), left_throw()}, {"3_1", "3_1*"}},
      {"square", {left_throw(), right_throw()}, {"3_1", "3_1*"}},
      {"granny", {right_throw(), right_throw()}, {"3_1", "3_1"}},
      {"granny", {left_throw(), left_throw()}, {"3_1*", "3_1*"}},
      {"double-overhand", {double_throw(true)}, {"5_2"}},
      {"double-overhand", {double_throw(false)}, {"5_2*"}},
      {"surgeon", {double_throw(true), left_throw()}, {"3_1*", "5_2"}},
      {"surgeon", {double_throw(false), right_throw()}, {"3_1", "5_2*"}},
      {"surgeon-granny", {double_throw(true), right_throw()}, {"3_1", "5_2"}},
      {"surgeon-granny", {double_throw(false), left_throw()}, {"3_1*", "5_2*"}},
      {"fls-intracorporeal", {double_throw(true), left_throw(), right_throw()}, {"3_1", "3_1*", "5_2"}},
      {"fls-intracorporeal", {double_throw(false), right_throw(), left_throw()}, {"3_1", "3_1*", "5_2*"}},
      {"figure-eight", {strand_polyline(rational_knot_word({2, 2}), 5)}, {"4_1"}},
      {"other", {right_throw(), strand_polyline(rational_knot_word({2, 2}), 5)}, {"3_1", "4_1"}},
  };
}

TEST(KnotClassify, SurgicalKnotsTiedAlongALine) {
  std::uint32_t seed = 100;
  for (const SurgicalCase& c : surgical_cases()) {
    // Fine (400 nodes, 60 per throw) and coarse (120 nodes, 10 per throw as in a simulator).
    for (const LineLayout layout : {LineLayout{400, 60, 3.0}, LineLayout{120, 10, 3.0}}) {
      const auto thread = tied_along_line(c.throws, layout);
      ASSERT_EQ(static_cast<int>(thread.size()), layout.node_count) << c.type;
      for (int trial = 0; trial < 2; ++trial) {
        auto moved = testing::transformed(testing::with_noise(thread, seed), testing::random_rotation(seed), 0.05,
                                          Eigen::Vector3d(0.1, -0.2, 0.3));
        ++seed;
        const KnotReport report = classify_knot(moved);
        EXPECT_EQ(to_string(report.type), c.type) << c.type << " nodes " << layout.node_count << " trial " << trial;
        EXPECT_EQ(factor_names(report), c.factors) << c.type << " nodes " << layout.node_count;
        EXPECT_FALSE(report.ambiguous);
      }
    }
  }
}

TEST(KnotClassify, PulledTightWithContacts) {
  // Flattening the thread (an orientation-preserving linear map keeps the knot) brings links into
  // near contact; the physics would then report contact pairs, which are handed over as well.
  std::uint32_t seed = 500;
  for (const SurgicalCase& c : surgical_cases()) {
    auto thread = tied_along_line(c.throws, LineLayout{120, 12, 3.0});
    for (auto& p : thread) p.z() *= 0.05;
    const double touching = 3.0 * testing::min_separation(thread);
    const auto contacts = testing::contacts_within(thread, touching);
    EXPECT_FALSE(contacts.empty());
    const auto moved = testing::transformed(thread, testing::random_rotation(seed++));
    const KnotReport report = classify_knot(moved, contacts);
    EXPECT_EQ(to_string(report.type), c.type);
    EXPECT_EQ(factor_names(report), c.factors) << c.type;
  }
}

TEST(KnotClassify, TailsPointingAnyWay) {
  // Bend both tails (beyond the knot) to point up, down, or back along the same side: the closure
  // at infinity must still give the square knot.
  const auto straight = tied_along_line({right_throw(), left_throw()}, LineLayout{160, 30, 3.0});
  double body_min = 1e9, body_max = -1e9, lane = -1e9;
  for (const auto& p : straight) lane = std::max(lane, p.y());
  for (const auto& p : straight) {
    if (p.y() < lane - 1e-9) {
      body_min = std::min(body_min, p.x());
      body_max = std::max(body_max, p.x());
    }
  }
  for (const auto& [left_up, right_up] : {std::pair{1.0, 1.0}, std::pair{-1.0, -1.0}, std::pair{1.0, -1.0}}) {
    auto bent = straight;
    for (auto& p : bent) {
      // Tail nodes beyond the bodies turn to vertical, hanging beside (or rising above) the knot.
      if (p.x() < body_min - 0.3) p = Eigen::Vector3d(body_min - 0.3, lane + left_up * (body_min - 0.3 - p.x()), p.z());
      if (p.x() > body_max + 0.3) p = Eigen::Vector3d(body_max + 0.3, lane + right_up * (p.x() - body_max - 0.3), p.z());
    }
    for (std::uint32_t seed = 0; seed < 3; ++seed) {
      const KnotReport report = classify_knot(testing::transformed(bent, testing::random_rotation(900 + seed)));
      EXPECT_EQ(to_string(report.type), "square") << left_up << " " << right_up;
    }
  }
}

TEST(KnotClassify, SameAnswerFromEveryGenericDirection) {
  const auto thread = tied_along_line({double_throw(true), left_throw(), right_throw()}, LineLayout{120, 14, 3.0});
  std::mt19937 random(7);
  std::normal_distribution<double> normal;
  for (int k = 0; k < 40; ++k) {
    KnotOptions options;
    options.projection_direction = Eigen::Vector3d(normal(random), normal(random), normal(random));
    const KnotReport report = classify_knot(thread, {}, options);
    EXPECT_EQ(to_string(report.type), "fls-intracorporeal") << options.projection_direction->transpose();
  }
}

TEST(KnotClassify, TangledUnknotsWithManyCrossings) {
  int most_crossings = 0;
  for (std::uint32_t seed = 1; seed <= 12; ++seed) {
    const auto thread = tangled_unknot(seed % 2 ? 80 : 200, seed);
    const KnotReport report = classify_knot(testing::transformed(thread, testing::random_rotation(seed)));
    EXPECT_EQ(to_string(report.type), "unknot") << "seed " << seed;
    EXPECT_TRUE(report.factors.empty());
    EXPECT_EQ(report.jones, LaurentPolynomial::monomial(1, 0));
    most_crossings = std::max(most_crossings, report.raw_crossings);
  }
  EXPECT_GT(most_crossings, 100);  // the projections really are tangled
}

// Issue 28.10: the cost grew without bound with the node count (a random walk of 10,000 nodes took
// 95 s, 100,000 over 120 s). A thread of more than KnotOptions::max_nodes is resampled along its arc
// first; a fine curve keeps its knot type, and the simulator's threads (at most 300 nodes here) are
// classified as they are.
TEST(KnotClassify, ALongThreadIsResampledSoTheCostIsBounded) {
  std::mt19937 random(28);
  std::uniform_real_distribution<double> step(-1.0, 1.0);
  std::vector<Eigen::Vector3d> walk{Eigen::Vector3d::Zero()};
  while (walk.size() < 10000) {
    const Eigen::Vector3d next = walk.back() + Eigen::Vector3d(step(random), step(random), step(random));
    walk.push_back(next.cwiseMax(-5.0).cwiseMin(5.0));
  }
  // The work is that of a curve of max_nodes nodes (2.3 s in Release for this tangle, against 95 s
  // unbounded; asserted by the count, not by a clock on a shared machine).
  const KnotReport tangle = classify_knot(walk);
  EXPECT_EQ(tangle.nodes_classified, KnotOptions{}.max_nodes);

  const auto square = tied_along_line({right_throw(), left_throw()}, LineLayout{300, 40, 3.0});
  const KnotReport as_is = classify_knot(square);
  EXPECT_EQ(to_string(as_is.type), "square");
  EXPECT_EQ(as_is.nodes_classified, static_cast<int>(square.size()));  // below the bound: as it is
  KnotOptions unbounded;
  unbounded.max_nodes = 0;
  const KnotReport whole = classify_knot(square, {}, unbounded);
  EXPECT_EQ(whole.raw_crossings, as_is.raw_crossings);
  EXPECT_EQ(whole.jones, as_is.jones);
  const KnotReport fine = classify_knot(resampled(square, 20000, false));
  EXPECT_EQ(to_string(fine.type), "square");
  EXPECT_EQ(factor_names(fine), (Names{"3_1", "3_1*"}));
}

TEST(KnotClassify, StraightAndWavyThreadsAreUnknots) {
  EXPECT_EQ(to_string(classify_knot(std::vector<Eigen::Vector3d>{{0, 0, 0}, {1, 0, 0}}).type), "unknot");
  std::vector<Eigen::Vector3d> helix;
  for (int k = 0; k < 120; ++k) helix.emplace_back(std::cos(0.5 * k), std::sin(0.5 * k), 0.02 * k);
  const KnotReport coil = classify_knot(helix);
  EXPECT_EQ(to_string(coil.type), "unknot");
  EXPECT_EQ(coil.crossings, 0);
}

TEST(KnotClassify, TooComplexIsSaidPlainly) {
  KnotOptions tiny;
  tiny.max_boundary_states = 1;
  const auto thread = opened_at_hull(strand_polyline(rational_knot_word({2, 1, 1, 1, 2}), 5));
  const KnotReport report = classify_knot(thread, {}, tiny);
  EXPECT_EQ(to_string(report.type), "too-complex");
  EXPECT_FALSE(report.identified);
  EXPECT_GT(report.crossings, 0);
}

TEST(KnotClassify, RejectsBadThreads) {
  auto field_of = [](const std::vector<Eigen::Vector3d>& points) {
    try {
      classify_knot(points);
    } catch (const InputError& e) {
      return e.field();
    }
    return std::string("no error");
  };
  EXPECT_EQ(field_of({}), "points");
  EXPECT_EQ(field_of({{1, 2, 3}}), "points");
  EXPECT_EQ(field_of({{1, 2, 3}, {1, 2, 3}, {1, 2, 3}}), "points");
  EXPECT_EQ(field_of({{0, 0, 0}, {1, std::nan(""), 0}}), "points[1]");
  // Repeated nodes are merged, not rejected, and contact pairs pointing at them are tolerated.
  auto thread = tied_along_line({right_throw(), left_throw()}, LineLayout{120, 20, 3.0});
  thread.insert(thread.begin() + 50, thread[50]);
  const std::vector<std::pair<int, int>> odd_contacts{{50, 70}, {-1, 3}, {2, 500}, {10, 11}};
  EXPECT_EQ(to_string(classify_knot(thread, odd_contacts).type), "square");
}

TEST(KnotClassify, SurgicalNames) {
  auto f = [](const char* name, bool mirror) { return KnotFactor{find_prime_knot(name), mirror}; };
  EXPECT_EQ(to_string(surgical_name({})), "unknot");
  EXPECT_EQ(to_string(surgical_name({f("3_1", true)})), "overhand");
  EXPECT_EQ(to_string(surgical_name({f("3_1", false), f("3_1", true)})), "square");
  EXPECT_EQ(to_string(surgical_name({f("3_1", true), f("3_1", true)})), "granny");
  EXPECT_EQ(to_string(surgical_name({f("5_2", true), f("3_1", false)})), "surgeon");
  EXPECT_EQ(to_string(surgical_name({f("5_2", true), f("3_1", true)})), "surgeon-granny");
  EXPECT_EQ(to_string(surgical_name({f("5_2", false), f("3_1", false), f("3_1", true)})), "fls-intracorporeal");
  EXPECT_EQ(to_string(surgical_name({f("5_2", false), f("3_1", false), f("3_1", false)})), "other");
  EXPECT_EQ(to_string(surgical_name({f("5_2", false), f("5_2", true)})), "other");
  EXPECT_EQ(to_string(surgical_name({f("4_1", false)})), "figure-eight");
  EXPECT_EQ(to_string(surgical_name({f("7_4", false)})), "other");
  EXPECT_EQ(to_string(surgical_name({f("3_1", false), f("3_1", true), f("3_1", false)})), "other");
}

}  // namespace
}  // namespace lapknot::topology
