// Throw events from the crossing tracker: see knot_sequence.hpp.
#include "lapknot/topology/knot_sequence.hpp"

#include <algorithm>

#include "lapknot/topology/knot_throws.hpp"

namespace lapknot::topology {

std::string_view throw_event_name(ThrowEventKind kind) {
  switch (kind) {
    case ThrowEventKind::formed: return "formed";
    case ThrowEventKind::wrapped: return "wrapped";
    case ThrowEventKind::laid_down: return "laid-down";
    case ThrowEventKind::slipped: return "slipped";
    case ThrowEventKind::air_knot: return "air-knot";
    case ThrowEventKind::undone: return "undone";
  }
  return "unknown";
}

namespace {

// Index into tracker.crossings() of the crossing with this id, -1 if it is gone.
int find_crossing(const CrossingTracker& tracker, int id) {
  const auto& list = tracker.crossings();
  for (std::size_t k = 0; k < list.size(); ++k) {
    if (list[k].id == id) return static_cast<int>(k);
  }
  return -1;
}

// Ids of the crossings that survive Reidemeister I/II reduction, between thread links only (the
// closure cannot be laid down), in order along the thread.
std::vector<int> essential_crossing_ids(const CrossingTracker& tracker) {
  std::vector<int> kept;
  simplified(tracker.gauss_code(), &kept);
  std::vector<const TrackedCrossing*> list;
  for (int k : kept) {
    const TrackedCrossing& c = tracker.crossings()[static_cast<std::size_t>(k)];
    if (c.segment_b < tracker.link_count()) list.push_back(&c);
  }
  std::sort(list.begin(), list.end(), [](const TrackedCrossing* x, const TrackedCrossing* y) { return x->segment_a < y->segment_a; });
  std::vector<int> ids;
  for (const TrackedCrossing* c : list) ids.push_back(c->id);
  return ids;
}

int crossings_of_throw(int wraps) { return 2 * wraps + 1; }  // 3_1, 5_2, 7_2

}  // namespace

ThrowSequence::ThrowSequence(ThrowSequenceOptions options) : options_(options) {}

const TrackedThrow* ThrowSequence::current() const {
  for (auto it = throws_.rbegin(); it != throws_.rend(); ++it) {
    if (!it->undone) return &*it;
  }
  return nullptr;
}

std::string ThrowSequence::current_text() const {
  static const char* const wrap_words[] = {"", "single", "double", "triple"};
  const TrackedThrow* t = current();
  if (!t) return "";
  const auto index = static_cast<std::size_t>(t - throws_.data());
  int live = 0;
  for (std::size_t k = 0; k <= index; ++k) live += throws_[k].undone ? 0 : 1;
  const std::string state = t->laid ? "laid down" : t->laid_at >= 0 ? "slipped" : "loose";
  return "throw " + std::to_string(live) + " " + wrap_words[std::clamp(t->wraps, 1, 3)] + " (" + std::string(to_string(t->sense)) + "), " + state;
}

void ThrowSequence::observe(const CrossingTracker& tracker, std::span<const int> grasped_nodes, std::span<const int> pad_nodes) {
  pad_.assign(static_cast<std::size_t>(tracker.link_count()) + 1, 0);
  for (int node : pad_nodes) {
    if (node >= 0 && node <= tracker.link_count()) pad_[static_cast<std::size_t>(node)] = 1;
  }
  if (tracker.knot().type != KnotType::kTooComplex) {
    const std::vector<std::string> names = sorted_factor_names(tracker.knot());
    if (names == stable_factors_) {
      candidate_since_ = -1;
    } else if (candidate_since_ < 0 || names != candidate_factors_) {
      candidate_factors_ = names;
      candidate_since_ = tracker.time();
    }
    if (candidate_since_ >= 0 && tracker.time() - candidate_since_ >= options_.settle_time) {
      accept(tracker, grasped_nodes);
      candidate_since_ = -1;
    }
  }
  refresh_crossings(tracker);
  follow_tightness(tracker);
}

void ThrowSequence::accept(const CrossingTracker& tracker, std::span<const int> grasped_nodes) {
  const std::vector<std::string>& names = candidate_factors_;
  const std::vector<std::string> gained = factors_minus(names, stable_factors_);
  const std::vector<std::string> lost = factors_minus(stable_factors_, names);
  auto latest_with = [&](const std::string& factor) {
    for (int k = static_cast<int>(throws_.size()) - 1; k >= 0; --k) {
      if (!throws_[static_cast<std::size_t>(k)].undone && throws_[static_cast<std::size_t>(k)].factor == factor) return k;
    }
    return -1;
  };
  auto form = [&](const std::string& factor, bool after_the_last) {
    if (const TrackedThrow* last = current(); after_the_last && last && last->laid_at < 0) {
      record(tracker, ThrowEventKind::air_knot, static_cast<int>(last - throws_.data()));
    }
    TrackedThrow t;
    t.wraps = throw_wraps(factor);
    t.sense = throw_sense(factor);
    t.factor = factor;
    t.formed_at = candidate_since_;
    throws_.push_back(t);
    tight_since_.push_back(-1);
    loose_since_.push_back(-1);
    assign_crossings(tracker, throws_.back());
    throws_.back().instrument = wrapping_instrument(tracker, throws_.back(), grasped_nodes);
    record(tracker, ThrowEventKind::formed, static_cast<int>(throws_.size()) - 1);
  };
  auto undo = [&](int k) {
    throws_[static_cast<std::size_t>(k)].undone = true;
    throws_[static_cast<std::size_t>(k)].laid = false;
    record(tracker, ThrowEventKind::undone, k);
  };
  if (lost.empty() && gained.size() == 1 && throw_wraps(gained[0]) > 0) {
    form(gained[0], true);
  } else if (gained.size() == 1 && lost.size() == 1 && throw_wraps(lost[0]) > 0 &&
             throw_wraps(gained[0]) > throw_wraps(lost[0]) && throw_sense(gained[0]) == throw_sense(lost[0]) && latest_with(lost[0]) >= 0) {
    const int k = latest_with(lost[0]);
    TrackedThrow& t = throws_[static_cast<std::size_t>(k)];
    t.factor = gained[0];
    t.wraps = throw_wraps(gained[0]);
    assign_crossings(tracker, t);
    record(tracker, ThrowEventKind::wrapped, k);
  } else if (gained.empty() && lost.size() == 1 && latest_with(lost[0]) >= 0) {
    undo(latest_with(lost[0]));
  } else {
    // Not one throw more or less: read the throws again from the factors (their order is not
    // known; their crossings are shared out along the thread).
    for (std::size_t k = 0; k < throws_.size(); ++k) {
      if (!throws_[k].undone) undo(static_cast<int>(k));
    }
    for (const std::string& f : names) {
      if (throw_wraps(f) > 0) form(f, false);
    }
  }
  stable_factors_ = names;
}

void ThrowSequence::assign_crossings(const CrossingTracker& tracker, TrackedThrow& t) {
  std::vector<int> owned;
  for (const TrackedThrow& other : throws_) {
    if (!other.undone) owned.insert(owned.end(), other.crossing_ids.begin(), other.crossing_ids.end());
  }
  const int wanted = crossings_of_throw(t.wraps) - static_cast<int>(t.crossing_ids.size());
  int added = 0;
  for (int id : essential_crossing_ids(tracker)) {
    if (added >= wanted) break;
    if (std::find(owned.begin(), owned.end(), id) != owned.end()) continue;
    t.crossing_ids.push_back(id);
    ++added;
  }
}

void ThrowSequence::refresh_crossings(const CrossingTracker& tracker) {
  bool short_of_crossings = false;
  for (TrackedThrow& t : throws_) {
    if (t.undone) continue;
    std::erase_if(t.crossing_ids, [&](int id) { return find_crossing(tracker, id) < 0; });
    short_of_crossings = short_of_crossings || static_cast<int>(t.crossing_ids.size()) < crossings_of_throw(t.wraps);
  }
  if (!short_of_crossings) return;
  // Crossings vanish as a throw is tightened (a Reidemeister move takes them away and the
  // reduced diagram keeps others): the throws short of crossings take the unowned ones of the
  // reduced diagram, oldest throw first.
  for (TrackedThrow& t : throws_) {
    if (!t.undone && static_cast<int>(t.crossing_ids.size()) < crossings_of_throw(t.wraps)) assign_crossings(tracker, t);
  }
}

void ThrowSequence::follow_tightness(const CrossingTracker& tracker) {
  const double now = tracker.time();
  for (std::size_t k = 0; k < throws_.size(); ++k) {
    TrackedThrow& t = throws_[k];
    if (t.undone) continue;
    t.tight = t.held = 0;
    for (int id : t.crossing_ids) {
      const int at = find_crossing(tracker, id);
      if (at < 0) continue;
      const TrackedCrossing& c = tracker.crossings()[static_cast<std::size_t>(at)];
      t.tight += c.tight ? 1 : 0;
      t.held += c.tight || on_pad(c.segment_a) || on_pad(c.segment_b) ? 1 : 0;
    }
    const int count = static_cast<int>(t.crossing_ids.size());
    if (count > 0 && t.held == count) {
      if (tight_since_[k] < 0) tight_since_[k] = now;
      if (!t.laid && now - tight_since_[k] >= options_.lay_time) {
        t.laid = true;
        if (t.laid_at < 0) t.laid_at = tight_since_[k];
        record(tracker, ThrowEventKind::laid_down, static_cast<int>(k));
      }
    } else {
      tight_since_[k] = -1;
    }
    if (t.laid && 2 * t.held < count) {
      if (loose_since_[k] < 0) loose_since_[k] = now;
      if (now - loose_since_[k] >= options_.slip_time) {
        t.laid = false;
        ++t.slips;
        record(tracker, ThrowEventKind::slipped, static_cast<int>(k));
      }
    } else {
      loose_since_[k] = -1;
    }
  }
}

bool ThrowSequence::on_pad(int link) const {
  const int last = static_cast<int>(pad_.size()) - 1;
  const int from = std::max(0, link - options_.pad_slack), to = std::min(last, link + 1 + options_.pad_slack);
  for (int node = from; node <= to; ++node) {
    if (pad_[static_cast<std::size_t>(node)]) return true;
  }
  return false;
}

void ThrowSequence::finish(const CrossingTracker& tracker) {
  if (const TrackedThrow* last = current(); last && last->laid_at < 0) {
    record(tracker, ThrowEventKind::air_knot, static_cast<int>(last - throws_.data()));
  }
}

int ThrowSequence::wrapping_instrument(const CrossingTracker& tracker, const TrackedThrow& t,
                                       std::span<const int> grasped_nodes) const {
  if (t.crossing_ids.empty()) return -1;
  int lo = tracker.link_count(), hi = 0;
  for (int id : t.crossing_ids) {
    const TrackedCrossing& c = tracker.crossings()[static_cast<std::size_t>(find_crossing(tracker, id))];
    lo = std::min(lo, c.segment_a);
    hi = std::max(hi, c.segment_b + 1);
  }
  const int last_node = tracker.link_count();
  const bool short_side_first = lo < last_node - hi;  // the tail from node 0 is the shorter
  int wrapped = -1, holders = 0;
  for (std::size_t i = 0; i < grasped_nodes.size(); ++i) {
    const int g = grasped_nodes[i];
    if (g < 0) continue;
    if (short_side_first ? g <= lo : g >= hi) {
      wrapped = static_cast<int>(i);
      ++holders;
    }
  }
  return holders == 1 ? wrapped : -1;
}

void ThrowSequence::record(const CrossingTracker& tracker, ThrowEventKind kind, int index) {
  ThrowEvent e;
  e.time = tracker.time();
  e.kind = kind;
  e.throw_index = index;
  e.state = throws_[static_cast<std::size_t>(index)];
  e.knot_type = tracker.knot().type;
  e.gauss = tracker.gauss_text();
  for (std::size_t k = 0; k < tracker.crossings().size(); ++k) {
    if (tracker.crossings()[k].tight) e.tight_crossings.push_back(static_cast<int>(k) + 1);
  }
  events_.push_back(std::move(e));
}

namespace {

void take_tracked_state(Throw& out, const TrackedThrow& t) {
  out.tracked = true;
  out.formed_at = t.formed_at;
  out.instrument = t.instrument;
  out.laid_at = t.laid_at;
  out.air_knot = t.laid_at < 0;
  out.slips = t.slips;
}

// "3_1,5_2*", or "none".
std::string factor_list_text(const std::vector<std::string>& factors) {
  std::string text;
  for (const std::string& f : factors) {
    if (!text.empty()) text += ",";
    text += f;
  }
  return text.empty() ? "none" : text;
}

}  // namespace

std::vector<Throw> scored_throws(std::span<const Throw> reference, std::span<const TrackedThrow> tracked, std::string* disagreement) {
  std::vector<const TrackedThrow*> live;
  for (const TrackedThrow& t : tracked) {
    if (!t.undone) live.push_back(&t);
  }
  std::vector<Throw> out(reference.begin(), reference.end());
  std::size_t next = 0, matched = 0;
  for (Throw& r : out) {
    for (std::size_t k = next; k < live.size(); ++k) {
      if (live[k]->factor != r.factor) continue;
      take_tracked_state(r, *live[k]);
      next = k + 1;
      ++matched;
      break;
    }
  }
  if (disagreement) disagreement->clear();
  if (matched == out.size() && matched == live.size()) return out;  // the tracked list, the classifier's times
  if (disagreement) {
    std::vector<std::string> mine, theirs;
    for (const TrackedThrow* t : live) mine.push_back(t->factor);
    for (const Throw& r : reference) theirs.push_back(r.factor);
    *disagreement = "the tracker's throws " + factor_list_text(mine) + ", the classifier's " + factor_list_text(theirs) +
                    ": the classifier's are scored";
  }
  return out;
}

}  // namespace lapknot::topology
