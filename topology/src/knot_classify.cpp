#include "lapknot/topology/knot_classify.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "lapknot/topology/knot_diagram.hpp"
#include "lapknot/topology/knot_projection.hpp"
#include "lapknot/topology/knot_samples.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::topology {

KnotType surgical_name(const std::vector<KnotFactor>& factors) {
  int right_trefoils = 0, left_trefoils = 0, right_52 = 0, left_52 = 0, figure_eights = 0, others = 0;
  for (const KnotFactor& f : factors) {
    const std::string& n = f.knot->name;
    if (n == "3_1") {
      (f.mirror ? left_trefoils : right_trefoils) += 1;
    } else if (n == "5_2") {
      (f.mirror ? left_52 : right_52) += 1;
    } else if (n == "4_1") {
      ++figure_eights;
    } else {
      ++others;
    }
  }
  const int trefoils = right_trefoils + left_trefoils;
  const int doubles = right_52 + left_52;
  if (others > 0) return KnotType::kOther;
  if (figure_eights > 0) return (figure_eights == 1 && trefoils == 0 && doubles == 0) ? KnotType::kFigureEight : KnotType::kOther;
  if (doubles == 0) {
    if (trefoils == 0) return KnotType::kUnknot;
    if (trefoils == 1) return KnotType::kOverhand;
    if (trefoils == 2) return right_trefoils == 1 ? KnotType::kSquare : KnotType::kGranny;
    return KnotType::kOther;
  }
  if (doubles > 1) return KnotType::kOther;
  // One double throw of sense s (right for 5_2, left for 5_2*).
  const int same = right_52 == 1 ? right_trefoils : left_trefoils;
  const int opposite = trefoils - same;
  if (trefoils == 0) return KnotType::kDoubleOverhand;
  if (trefoils == 1) return opposite == 1 ? KnotType::kSurgeon : KnotType::kSurgeonGranny;
  if (trefoils == 2 && same == 1 && opposite == 1) return KnotType::kFlsIntracorporeal;
  return KnotType::kOther;
}

namespace {

// Resamples the thread to `count` nodes evenly along its arc (the ends kept), and moves each
// contact pair onto the new links that hold the middles of its old links.
void bound_node_count(std::vector<Eigen::Vector3d>& nodes, std::vector<std::pair<int, int>>& contacts, int count) {
  std::vector<double> along(nodes.size(), 0.0);
  for (std::size_t i = 1; i < nodes.size(); ++i) along[i] = along[i - 1] + (nodes[i] - nodes[i - 1]).norm();
  const double spacing = along.back() / (count - 1);
  auto new_link = [&](int link) {
    const double middle = 0.5 * (along[static_cast<std::size_t>(link)] + along[static_cast<std::size_t>(link) + 1]);
    return std::clamp(static_cast<int>(middle / spacing), 0, count - 2);
  };
  std::vector<std::pair<int, int>> moved;
  for (const auto& [a, b] : contacts) {
    const int na = new_link(a), nb = new_link(b);
    if (std::abs(na - nb) > 1) moved.emplace_back(std::min(na, nb), std::max(na, nb));
  }
  std::sort(moved.begin(), moved.end());
  moved.erase(std::unique(moved.begin(), moved.end()), moved.end());
  contacts = std::move(moved);
  nodes = resampled(nodes, count, false);
}

}  // namespace

KnotReport classify_knot(std::span<const Eigen::Vector3d> points, std::span<const std::pair<int, int>> contact_pairs,
                         const KnotOptions& options) {
  // Clean input: finite points, consecutive duplicates merged (their links vanish, and link
  // indices of the contact pairs are renumbered accordingly).
  std::vector<Eigen::Vector3d> nodes;
  std::vector<int> node_of_input(points.size(), -1);
  double extent = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      throw InputError("thread", "points[" + std::to_string(i) + "]", "coordinates must be finite numbers");
    }
    extent = std::max(extent, points[i].cwiseAbs().maxCoeff());
  }
  const double duplicate_distance = 1e-12 * std::max(extent, 1e-300);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (nodes.empty() || (points[i] - nodes.back()).norm() > duplicate_distance) nodes.push_back(points[i]);
    node_of_input[i] = static_cast<int>(nodes.size()) - 1;
  }
  if (nodes.size() < 2) throw InputError("thread", "points", "needs at least 2 distinct points, got " + std::to_string(nodes.size()));
  std::vector<std::pair<int, int>> contacts;
  for (const auto& [a, b] : contact_pairs) {
    if (a < 0 || b < 0 || static_cast<std::size_t>(a) + 1 >= points.size() || static_cast<std::size_t>(b) + 1 >= points.size()) continue;
    const int la = node_of_input[static_cast<std::size_t>(a)];
    const int lb = node_of_input[static_cast<std::size_t>(b)];
    // A link that collapsed onto a duplicate node has no segment any more.
    if (la == node_of_input[static_cast<std::size_t>(a) + 1] || lb == node_of_input[static_cast<std::size_t>(b) + 1]) continue;
    contacts.emplace_back(la, lb);
  }
  if (options.max_nodes >= 2 && nodes.size() > static_cast<std::size_t>(options.max_nodes)) {
    bound_node_count(nodes, contacts, options.max_nodes);
  }

  std::optional<KnotReport> chosen;
  auto evaluate = [&](const ThreadProjection& projection) {
    KnotReport report = knot_of_diagram(projection.code, options);
    report.projection_direction = projection.direction;
    report.projection_margin = projection.margin;
    report.nodes_classified = static_cast<int>(nodes.size());
    return report;
  };
  auto solved = [](const KnotReport& r) { return r.type != KnotType::kTooComplex; };
  if (options.projection_direction) {
    chosen = evaluate(project_thread(nodes, contacts, *options.projection_direction));
  } else {
    // Projections are cheap, the bracket is not: project along the candidates until one is clear
    // of degeneracies (else rank them all by margin), then evaluate the best; a diagram too complex
    // in one direction may still simplify in the next.
    const std::vector<Eigen::Vector3d>& directions = candidate_projection_directions();
    std::vector<ThreadProjection> projections;
    std::size_t next_direction = 0;
    while (next_direction < directions.size()) {
      projections.push_back(project_thread(nodes, contacts, directions[next_direction++]));
      if (projections.back().margin >= options.good_margin) break;
    }
    for (int round = 0; round < 2 && !(chosen && solved(*chosen)); ++round) {
      if (round == 1) {  // nothing solved yet: bring in the directions not projected so far
        projections.clear();
        while (next_direction < directions.size()) projections.push_back(project_thread(nodes, contacts, directions[next_direction++]));
      }
      std::stable_sort(projections.begin(), projections.end(),
                       [](const ThreadProjection& a, const ThreadProjection& b) { return a.margin > b.margin; });
      for (const ThreadProjection& projection : projections) {
        KnotReport r = evaluate(projection);
        const bool done = solved(r);
        if (!chosen || done) chosen = std::move(r);
        if (done) break;
      }
    }
  }
  return std::move(*chosen);
}

KnotReport knot_of_diagram(const GaussCode& code, const KnotOptions& options) {
  KnotReport report;
  const GaussCode reduced = simplified(code);
  std::optional<LaurentPolynomial> jones;
  if (has_monotone_base_point(reduced)) {
    jones = LaurentPolynomial::monomial(1, 0);
  } else {
    JonesOptions jones_options;
    jones_options.max_boundary_states = options.max_boundary_states;
    jones = jones_polynomial(reduced, jones_options);
  }
  report.raw_crossings = code.crossing_count();
  report.crossings = reduced.crossing_count();
  report.writhe = writhe(reduced);
  if (!jones) {
    report.type = KnotType::kTooComplex;
    report.jones_text = "";
    return report;
  }
  report.jones = *jones;
  report.jones_text = report.jones.to_text("t");
  report.determinant = std::abs(report.jones.evaluate(-1));
  report.vassiliev_v2 = -report.jones.second_derivative_at_one() / 6;
  const JonesFactorisation factorisation = factorise_jones(report.jones, options.max_factors);
  report.identified = factorisation.found;
  report.ambiguous = factorisation.ambiguous;
  if (!factorisation.found) {
    report.type = KnotType::kOther;
    return report;
  }
  for (const KnotFactor& f : factorisation.factors) {
    report.factors.push_back({f.name(), f.chirality(), f.knot->crossing_number});
  }
  report.type = surgical_name(factorisation.factors);
  return report;
}

}  // namespace lapknot::topology
