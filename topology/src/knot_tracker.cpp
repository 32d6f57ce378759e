// Crossing tracker: see knot_tracker.hpp for the design.
//
// One update = project, (re)build the broad phase if a node has moved half the reach since the
// last build, find this step's crossings, match them to the last step's, explain what appeared,
// vanished or moved as Reidemeister moves, mark the tight ones, and evaluate the knot type again
// only when the change was not such a move. Matching is by link pair: the same pair, else a pair
// whose links are within `slide_links` of the old ones along the closed curve (a crossing slides
// from link to link as the thread moves, and from an end's last link onto its closure ray).
#include "lapknot/topology/knot_tracker.hpp"

#include <algorithm>
#include <cmath>

#include "lapknot/topology/knot_projection.hpp"
#include "lapknot/topology/knot_throws.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::topology {

namespace {

// The closure segments that can cross anything (close_at_infinity's layout): the last end's ray
// and lead, the first end's lead and ray; the circle lies outside every picture of the rest.
constexpr int kClosureSegments = 15;
std::array<int, 4> moving_closure_segments(int node_count) {
  return {node_count - 1, node_count, node_count + 13, node_count + 14};
}

// Index distance along a closed curve of `count` segments.
int cyclic_distance(int x, int y, int count) {
  const int d = std::abs(x - y);
  return std::min(d, count - d);
}

// Positions of the two passes of each crossing in a code: [under, over].
void pass_positions(const GaussCode& code, std::vector<std::array<int, 2>>& at) {
  at.assign(code.signs.size(), {-1, -1});
  for (std::size_t k = 0; k < code.events.size(); ++k) {
    const GaussEvent& e = code.events[k];
    at[static_cast<std::size_t>(e.crossing)][e.over ? 1 : 0] = static_cast<int>(k);
  }
}

bool next_to(int x, int y, int count) { return cyclic_distance(x, y, count) == 1; }

// Crossings ordered by their link pair, as match_and_explain sorts and searches them.
bool by_link_pair(const TrackedCrossing& x, const TrackedCrossing& y) {
  return x.segment_a != y.segment_a ? x.segment_a < y.segment_a : x.segment_b < y.segment_b;
}

}  // namespace

CrossingTracker::CrossingTracker(CrossingTrackerOptions options) : options_(std::move(options)) {
  direction_ = options_.direction.norm() > 0 ? options_.direction.normalized() : candidate_projection_directions().front();
  frame_ = projection_frame(direction_);
}

void CrossingTracker::reset() {
  started_ = false;
  crossings_.clear();
  code_ = {};
  knot_ = {};
  change_ = {};
}

const DiagramChange& CrossingTracker::update(double time, std::span<const Eigen::Vector3d> points,
                                             std::span<const std::pair<int, int>> contact_pairs) {
  if (points.size() < 2) throw InputError("thread", "points", "needs at least 2 points, got " + std::to_string(points.size()));
  if (static_cast<int>(points.size()) - 1 != link_count_) {
    link_count_ = static_cast<int>(points.size()) - 1;
    tree_ = physics::SphereTree(link_count_);
    reset();
  }
  time_ = time;
  change_ = {};
  ++stats_.updates;
  const bool stale = project(points);
  if (!started_ || stale) build_broad_phase();
  find_crossings();
  match_and_explain();
  mark_tight(contact_pairs);
  const bool first = !started_;
  started_ = true;
  if (first || change_.flipped > 0 || change_.unexplained) evaluate();
  return change_;
}

bool CrossingTracker::project(std::span<const Eigen::Vector3d> points) {
  // One pass: the view-frame nodes, whether every coordinate is finite
  // (a NaN or infinity spreads into the sum; only then is the bad node looked for), and how far
  // the nodes have moved since the broad phase was built.
  view_.resize(points.size());
  built_at_.resize(points.size(), Eigen::Vector2d::Zero());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  bool repeated = false;
  double moved_squared = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    sum += points[i];
    repeated = repeated || (i > 0 && points[i] == points[i - 1]);
    view_[i] = frame_ * points[i];
    moved_squared = std::max(moved_squared, (view_[i].head<2>() - built_at_[i]).squaredNorm());
  }
  if (!sum.allFinite() || repeated) {
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (!points[i].allFinite()) throw InputError("thread", "points[" + std::to_string(i) + "]", "coordinates must be finite numbers");
      if (i > 0 && points[i] == points[i - 1]) {
        throw InputError("thread", "points[" + std::to_string(i) + "]", "equals the node before it (consecutive nodes must differ)");
      }
    }
  }
  closure_ = closure_ends(view_);
  return moved_squared > 0.25 * options_.reach * options_.reach;  // a node moved over reach / 2
}

void CrossingTracker::build_broad_phase() {
  // Each link's picture lies in its disc; a node that moves at most reach/2 keeps it within the
  // disc padded by reach/2, so two links whose padded discs did not overlap cannot cross before
  // the next build.
  for (int i = 0; i < link_count_; ++i) {
    const Eigen::Vector2d a = view_[static_cast<std::size_t>(i)].head<2>();
    const Eigen::Vector2d b = view_[static_cast<std::size_t>(i) + 1].head<2>();
    const Eigen::Vector2d middle = 0.5 * (a + b);
    tree_.set_leaf(i, Eigen::Vector3d(middle.x(), middle.y(), 0.0), 0.5 * (b - a).norm() + 0.5 * options_.reach);
  }
  tree_.refit();
  pairs_.clear();
  tree_.find_self_pairs(pairs_, 1);
  stats_.watched_pairs = static_cast<long>(pairs_.size());
  built_at_.resize(view_.size());
  for (std::size_t i = 0; i < view_.size(); ++i) built_at_[i] = view_[i].head<2>();
  change_.rebuilt_broad_phase = true;
  ++stats_.broad_phase_builds;
}

void CrossingTracker::find_crossings() {
  found_.clear();
  const int node_count = link_count_ + 1;
  const int segment_count = node_count + kClosureSegments;
  auto add = [&](int a, int b) {
    if (const auto x = segment_crossing(point(a), point(a + 1), point(b), point(b + 1))) {
      found_.push_back({-1, a, b, x->s, x->t, x->a_over, x->sign, false, time_});
    }
  };
  for (const physics::LinkPair& p : pairs_) {
    // segment_crossing's first side test, inline: most watched pairs stop here.
    const auto a = static_cast<std::size_t>(p.a), b = static_cast<std::size_t>(p.b);
    const double o1 = picture_orientation(view_[a], view_[a + 1], view_[b]);
    const double o2 = picture_orientation(view_[a], view_[a + 1], view_[b + 1]);
    if ((o1 >= 0) != (o2 >= 0)) add(p.a, p.b);
  }
  // The closure's moving segments against every link: a link can cross the segment only if its
  // nodes lie on both sides of the segment's line (the same side test segment_crossing makes).
  const std::array<int, 4> closure = moving_closure_segments(node_count);
  side_.resize(static_cast<std::size_t>(node_count));
  for (int c : closure) {
    const Eigen::Vector3d& p = point(c);
    const Eigen::Vector3d& q = point(c + 1);
    // A lead runs outward in the picture from its far point: beyond the thread's bounding
    // circle (the closure's radius about its centroid) it meets no link.
    if ((c == node_count || c == node_count + 13) &&
        std::min((p.head<2>() - closure_.centroid.head<2>()).norm(), (q.head<2>() - closure_.centroid.head<2>()).norm()) >
            closure_.radius * (1 + 1e-9)) {
      continue;
    }
    for (int i = 0; i < node_count; ++i) side_[static_cast<std::size_t>(i)] = picture_orientation(p, q, view_[static_cast<std::size_t>(i)]);
    for (int link = 0; link < link_count_; ++link) {
      if (cyclic_distance(link, c, segment_count) <= 1) continue;
      if ((side_[static_cast<std::size_t>(link)] >= 0) == (side_[static_cast<std::size_t>(link) + 1] >= 0)) continue;
      add(link, c);
    }
  }
  for (std::size_t i = 0; i < closure.size(); ++i) {
    for (std::size_t j = i + 1; j < closure.size(); ++j) {
      if (cyclic_distance(closure[i], closure[j], segment_count) > 1) add(closure[i], closure[j]);
    }
  }
}

void CrossingTracker::rebuild_code(std::vector<TrackedCrossing>& list, GaussCode& code) {
  // Passes in order along the curve; crossings renumbered by their first pass.
  std::vector<std::pair<double, int>>& order = order_;
  order.clear();
  for (std::size_t k = 0; k < list.size(); ++k) {
    order.emplace_back(list[k].segment_a + list[k].fraction_a, static_cast<int>(2 * k));
    order.emplace_back(list[k].segment_b + list[k].fraction_b, static_cast<int>(2 * k + 1));
  }
  std::sort(order.begin(), order.end());
  code.events.clear();
  code.signs.clear();
  std::vector<int>& number = number_;  // new number of each crossing
  number.assign(list.size(), -1);
  for (const auto& [parameter, pass] : order) {
    const std::size_t k = static_cast<std::size_t>(pass / 2);
    if (number[k] < 0) {
      number[k] = static_cast<int>(code.signs.size());
      code.signs.push_back(list[k].sign);
    }
    const bool on_a = pass % 2 == 0;
    code.events.push_back({number[k], on_a == list[k].a_over});
  }
  // Reorder the list to match the numbering.
  sorted_.resize(list.size());
  for (std::size_t k = 0; k < list.size(); ++k) sorted_[static_cast<std::size_t>(number[k])] = list[k];
  list.swap(sorted_);
}

void CrossingTracker::match_and_explain() {
  std::sort(found_.begin(), found_.end(), by_link_pair);
  match_of_previous_.assign(crossings_.size(), -1);
  taken_.assign(found_.size(), 0);
  match_same_pairs();
  match_slid_pairs();
  number_new_crossings();
  rebuild_code(found_, found_code_);
  list_appeared_and_vanished();
  if (started_) explain_changes();
  crossings_.swap(found_);
  code_.events.swap(found_code_.events);
  code_.signs.swap(found_code_.signs);
  if (change_.unexplained) ++stats_.unexplained;
  stats_.flips += change_.flipped;
}

void CrossingTracker::carry(std::size_t previous, std::size_t found, bool swapped) {
  // The found crossing is the previous one: it keeps its id and age; a strand that went from over
  // to under is a flip, a sign that changed alone is unexplained.
  const TrackedCrossing& old = crossings_[previous];
  TrackedCrossing& now = found_[found];
  now.id = old.id;
  now.since = old.since;
  taken_[found] = 1;
  match_of_previous_[previous] = static_cast<int>(found);
  const bool same_strand_over = swapped ? (old.a_over != now.a_over) : (old.a_over == now.a_over);
  if (!same_strand_over) {
    ++change_.flipped;
  } else if (old.sign != now.sign) {
    change_.unexplained = true;
  }
}

void CrossingTracker::match_same_pairs() {
  // The same link pair (found_ is sorted by link pair).
  for (std::size_t k = 0; k < crossings_.size(); ++k) {
    const TrackedCrossing& old = crossings_[k];
    const auto it = std::lower_bound(found_.begin(), found_.end(), old, by_link_pair);
    if (it != found_.end() && it->segment_a == old.segment_a && it->segment_b == old.segment_b && !taken_[static_cast<std::size_t>(it - found_.begin())]) {
      carry(k, static_cast<std::size_t>(it - found_.begin()), false);
    }
  }
}

void CrossingTracker::match_slid_pairs() {
  // A pair of nearby links (the crossing slid), the nearest first.
  const int segment_count = link_count_ + 1 + kClosureSegments;
  const int window = options_.slide_links;
  for (std::size_t k = 0; k < crossings_.size(); ++k) {
    if (match_of_previous_[k] >= 0) continue;
    const TrackedCrossing& old = crossings_[k];
    int best = -1, best_distance = 1 << 30;
    bool best_swapped = false;
    for (std::size_t f = 0; f < found_.size(); ++f) {
      if (taken_[f]) continue;
      const TrackedCrossing& now = found_[f];
      for (bool swapped : {false, true}) {
        const int da = cyclic_distance(old.segment_a, swapped ? now.segment_b : now.segment_a, segment_count);
        const int db = cyclic_distance(old.segment_b, swapped ? now.segment_a : now.segment_b, segment_count);
        if (da <= window && db <= window && da + db < best_distance) {
          best = static_cast<int>(f), best_distance = da + db, best_swapped = swapped;
        }
      }
    }
    if (best >= 0) {
      carry(k, static_cast<std::size_t>(best), best_swapped);
      ++change_.slid;
    }
  }
}

void CrossingTracker::number_new_crossings() {
  // What no previous crossing matched appeared now: a new id.
  appeared_ids_.clear();
  for (std::size_t f = 0; f < found_.size(); ++f) {
    if (taken_[f]) continue;
    found_[f].id = next_id_++;
    found_[f].since = time_;
    appeared_ids_.push_back(found_[f].id);
  }
}

void CrossingTracker::list_appeared_and_vanished() {
  // vanished_: indices into crossings_ (= crossing numbers of code_); appeared_: into found_ as
  // rebuild_code numbered it (= crossing numbers of found_code_).
  vanished_.clear();
  for (std::size_t k = 0; k < crossings_.size(); ++k) {
    if (match_of_previous_[k] < 0) vanished_.push_back(static_cast<int>(k));
  }
  appeared_.clear();
  for (std::size_t k = 0; k < found_.size(); ++k) {
    if (std::find(appeared_ids_.begin(), appeared_ids_.end(), found_[k].id) != appeared_ids_.end()) appeared_.push_back(static_cast<int>(k));
  }
  change_.appeared = static_cast<int>(appeared_.size());
  change_.vanished = static_cast<int>(vanished_.size());
}

void CrossingTracker::explain_changes() {
  explain_appearances(appeared_, found_code_, found_);
  explain_appearances(vanished_, code_, crossings_);
  // Persisting crossings met in another order along the curve: Reidemeister III (the base point
  // is node 0, so compare the sequences up to rotation).
  std::vector<std::pair<int, bool>>& before = before_;
  std::vector<std::pair<int, bool>>& after = after_;
  before.clear();
  after.clear();
  for (const GaussEvent& e : code_.events) {
    if (match_of_previous_[static_cast<std::size_t>(e.crossing)] >= 0) before.emplace_back(crossings_[static_cast<std::size_t>(e.crossing)].id, e.over);
  }
  for (const GaussEvent& e : found_code_.events) {
    if (std::find(appeared_.begin(), appeared_.end(), e.crossing) == appeared_.end()) after.emplace_back(found_[static_cast<std::size_t>(e.crossing)].id, e.over);
  }
  if (before.empty()) return;
  const auto start = std::find(after.begin(), after.end(), before.front());
  if (start == after.end()) {
    change_.unexplained = true;
  } else {
    std::rotate(after.begin(), start, after.end());
    change_.reordered = before != after;
  }
}

void CrossingTracker::explain_appearances(std::vector<int>& unmatched, const GaussCode& code,
                                          const std::vector<TrackedCrossing>& list) {
  // A crossing that appears (vanishes) without changing the knot is a kink, its two passes
  // consecutive, or one of a bigon: two crossings passed one after the other by one strand, over
  // both, and one after the other by another, under both, of opposite signs. Tested in the code
  // that holds them (the new one for appearances, the old one for vanishings).
  if (unmatched.empty()) return;
  const int m = static_cast<int>(code.events.size());
  std::vector<std::array<int, 2>>& at = at_;
  pass_positions(code, at);
  std::vector<char>& done = done_;
  done.assign(unmatched.size(), 0);
  for (std::size_t i = 0; i < unmatched.size(); ++i) {
    const auto& p = at[static_cast<std::size_t>(unmatched[i])];
    if (next_to(p[0], p[1], m)) {
      done[i] = 1;
      ++change_.reidemeister_1;
    }
  }
  for (std::size_t i = 0; i < unmatched.size(); ++i) {
    for (std::size_t j = i + 1; j < unmatched.size() && !done[i]; ++j) {
      if (done[j]) continue;
      const auto c1 = static_cast<std::size_t>(unmatched[i]), c2 = static_cast<std::size_t>(unmatched[j]);
      if (list[c1].sign == list[c2].sign) continue;
      if (next_to(at[c1][0], at[c2][0], m) && next_to(at[c1][1], at[c2][1], m)) {
        done[i] = done[j] = 1;
        ++change_.reidemeister_2;
      }
    }
  }
  if (std::find(done.begin(), done.end(), 0) != done.end()) change_.unexplained = true;
}

void CrossingTracker::mark_tight(std::span<const std::pair<int, int>> contact_pairs) {
  for (TrackedCrossing& c : crossings_) c.tight = false;
  if (crossings_.empty() || contact_pairs.empty()) return;
  // The pairs by link (counting sort into first_partner_ / partners_): each crossing then looks
  // at the few pairs of the links beside its own instead of at all of them.
  const auto links = static_cast<std::size_t>(link_count_);
  first_partner_.assign(links + 1, 0);
  for (const auto& [i, j] : contact_pairs) {
    if (i >= 0 && j >= 0 && i < link_count_ && j < link_count_) ++first_partner_[static_cast<std::size_t>(std::min(i, j)) + 1];
  }
  for (std::size_t l = 0; l < links; ++l) first_partner_[l + 1] += first_partner_[l];
  partners_.resize(static_cast<std::size_t>(first_partner_[links]));
  fill_.assign(first_partner_.begin(), first_partner_.end() - 1);
  for (const auto& [i, j] : contact_pairs) {
    if (i < 0 || j < 0 || i >= link_count_ || j >= link_count_) continue;
    partners_[static_cast<std::size_t>(fill_[static_cast<std::size_t>(std::min(i, j))]++)] = std::max(i, j);
  }
  const int slack = options_.contact_slack;
  for (TrackedCrossing& c : crossings_) {
    if (c.segment_b >= link_count_) continue;  // the closure touches nothing
    for (int lo = std::max(0, c.segment_a - slack); lo <= std::min(link_count_ - 1, c.segment_a + slack) && !c.tight; ++lo) {
      for (int k = first_partner_[static_cast<std::size_t>(lo)]; k < first_partner_[static_cast<std::size_t>(lo) + 1]; ++k) {
        if (std::abs(partners_[static_cast<std::size_t>(k)] - c.segment_b) <= slack) {
          c.tight = true;
          break;
        }
      }
    }
  }
}

void CrossingTracker::evaluate() {
  const KnotType before = knot_.type;
  const std::vector<std::string> before_factors = sorted_factor_names(knot_);
  knot_ = knot_of_diagram(code_, options_.knot);
  knot_.projection_direction = direction_;
  double margin = 1.0;
  const int node_count = link_count_ + 1;
  for (const TrackedCrossing& c : crossings_) {
    const auto x = segment_crossing(point(c.segment_a), point(c.segment_a + 1), point(c.segment_b), point(c.segment_b + 1));
    if (x) margin = std::min(margin, x->margin());
  }
  knot_.projection_margin = margin;
  knot_.nodes_classified = node_count;
  change_.evaluated = true;
  change_.type_changed = before != knot_.type || before_factors != sorted_factor_names(knot_);
  ++stats_.evaluations;
}

void CrossingTracker::adopt(const KnotReport& reference) {
  knot_ = reference;
  ++stats_.adopted;
}

int CrossingTracker::tight_count() const {
  return static_cast<int>(std::count_if(crossings_.begin(), crossings_.end(), [](const TrackedCrossing& c) { return c.tight; }));
}

std::string CrossingTracker::gauss_text() const {
  std::string text;
  for (const GaussEvent& e : code_.events) {
    if (!text.empty()) text += ' ';
    text += e.over ? 'O' : 'U';
    text += std::to_string(e.crossing + 1);
    text += code_.signs[static_cast<std::size_t>(e.crossing)] > 0 ? '+' : '-';
  }
  return text;
}

}  // namespace lapknot::topology
