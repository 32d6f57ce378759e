#include "lapknot/training/security.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <ctime>
#include <span>

#include "lapknot/topology/knot_classify.hpp"
#include "lapknot/physics/environment.hpp"
#include "lapknot/physics/simulator.hpp"

namespace lapknot::training {

using physics::Vec3;

namespace {

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// One wound edge: a rigid group of the bite's nodes, moved apart from the other along `outward`.
struct WoundEdge {
  int first = 0, last = 0;      // nodes
  std::vector<Vec3> rest;       // their positions as the pull begins
  Vec3 outward = Vec3::Zero();  // unit
  double opening = 0;           // m moved along outward
  double pull = 0;              // N, the thread's pull on the edge against outward (last step)
};

Vec3 centroid(const physics::ThreadState& state, int first, int last) {
  Vec3 sum = Vec3::Zero();
  for (int i = first; i <= last; ++i) sum += state.position[i];
  return sum / static_cast<double>(last - first + 1);
}

// The two wound edges of the bite [first, last] cut after node `cut`, and the controls that pin
// their nodes (in edge order), each edge to move away from the other along the line between them.
void make_edges(const physics::ThreadState& state, int first, int cut, int last, std::array<WoundEdge, 2>& edges,
                std::vector<physics::ControlNode>& controls) {
  edges[0].first = first;
  edges[0].last = cut;
  edges[1].first = cut + 1;
  edges[1].last = last;
  const Vec3 across = (centroid(state, cut + 1, last) - centroid(state, first, cut)).normalized();
  edges[0].outward = -across;
  edges[1].outward = across;
  for (WoundEdge& edge : edges) {
    for (int i = edge.first; i <= edge.last; ++i) {
      edge.rest.push_back(state.position[i]);
      physics::ControlNode c;
      c.node = i;
      c.kind = physics::ControlNode::Kind::Pose;
      c.position = state.position[i];
      controls.push_back(c);
    }
  }
}

// Each edge moves on under the ramp's force against the thread's pull of the last step.
void move_edges(std::array<WoundEdge, 2>& edges, std::vector<physics::ControlNode>& controls, double force,
                const SecurityPull& pull, double dt) {
  std::size_t ci = 0;
  for (WoundEdge& edge : edges) {
    const double speed = std::clamp((force - edge.pull) / pull.edge_damping, -pull.max_edge_speed, pull.max_edge_speed);
    edge.opening += speed * dt;
    for (const Vec3& p : edge.rest) controls[ci++].position = p + edge.opening * edge.outward;
  }
}

// The thread's pull on each edge (against its outward direction) from the forces on its nodes.
void read_edge_pulls(std::array<WoundEdge, 2>& edges, std::span<const Vec3> control_forces) {
  std::size_t ci = 0;
  for (WoundEdge& edge : edges) {
    Vec3 on_edge = Vec3::Zero();
    for (int i = edge.first; i <= edge.last; ++i) on_edge += control_forces[ci++];
    edge.pull = -on_edge.dot(edge.outward);
  }
}

double max_link_tension(const physics::ThreadModel& model, const physics::ThreadState& state) {
  double peak = 0;
  for (int link = 0; link + 1 < state.node_count(); ++link) {
    if (state.intact(link)) peak = std::max(peak, physics::link_tension(model, state, link));
  }
  return peak;
}

// Material (rest-length) coordinates where the two standing parts enter the knot: on the side of
// node 0 the contact point nearest the bite, and on the far side likewise; a side without contact
// enters at its free end (its whole ear let through).
struct KnotEntries {
  double near = 0, far = 0;  // m of rest length from node 0
  bool both = false;         // a contact on each side: the loop is closed by the knot
};
KnotEntries knot_entries(std::span<const physics::Contact> contacts, std::span<const double> arc, std::span<const double> rest,
                         int bite_first, int bite_last, double touching) {
  KnotEntries e{arc.front(), arc.back()};
  bool near_found = false, far_found = false;
  for (const physics::Contact& c : contacts) {
    if (c.distance > touching) continue;
    for (const auto& [link, param] : {std::pair{c.link_a, c.s}, std::pair{c.link_b, c.t}}) {
      const double at = arc[link] + param * rest[link];
      if (link < bite_first) {
        e.near = std::max(e.near, at);
        near_found = true;
      }
      if (link >= bite_last) {
        e.far = std::min(e.far, at);
        far_found = true;
      }
    }
  }
  e.both = near_found && far_found;
  return e;
}

// The knot set as a surgeon sets it: both ears pulled along their tails with the wound held shut
// (`held`: the bite's controls), then let go for as long. False on a physics fault.
bool set_knot(physics::Simulator& sim, physics::ThreadState& state, const std::vector<physics::ControlNode>& held,
              const SecurityPull& pull, double dt) {
  const int n = state.node_count();
  const int back = std::min(5, n - 1);
  std::vector<physics::ControlNode> setting = held;
  for (const int end : {0, n - 1}) {
    physics::ControlNode ear;
    ear.node = end;
    ear.kind = physics::ControlNode::Kind::Force;
    const int inner = end == 0 ? back : n - 1 - back;
    ear.force = pull.set_force * (state.position[end] - state.position[inner]).normalized();
    setting.push_back(ear);
  }
  const long steps = std::lround(pull.set_time / dt);
  for (long k = 0; k < 2 * steps; ++k) {
    if (sim.step(state, k < steps ? setting : held, dt).status != physics::StepStatus::Ok) return false;
  }
  return true;
}

// The knot at rest with its wound open: the bite cut at its middle link into two edges that pull
// apart. Returns the cut link.
int open_wound(physics::ThreadState& state, int bite_first, int bite_last) {
  for (auto& v : state.velocity) v.setZero();
  std::fill(state.torsion_rate.begin(), state.torsion_rate.end(), 0.0);
  const int cut = (bite_first + bite_last) / 2;
  if (state.intact(cut)) {
    state.parted.insert(std::upper_bound(state.parted.begin(), state.parted.end(), cut), cut);
  }
  return cut;
}

// What the steps of a pull share: the bite, the wound's two edges and the controls that pin them,
// and each node's rest-length coordinate (to measure the loop).
struct WoundPull {
  int bite_first = 0, bite_last = 0;
  std::size_t parted_before = 0;               // links parted as the pull began: more, and it broke
  std::array<WoundEdge, 2> edges;
  std::vector<physics::ControlNode> controls;  // the edges' nodes, in edge order
  std::vector<double> arc;                     // m of rest length from node 0, per node
  double touching = 0;                         // m: a contact this close holds the loop
};

WoundPull open_pull(const physics::ThreadModel& model, physics::ThreadState& state, int bite_first, int bite_last) {
  WoundPull wound;
  wound.bite_first = bite_first;
  wound.bite_last = bite_last;
  const int cut = open_wound(state, bite_first, bite_last);
  wound.parted_before = state.parted.size();
  make_edges(state, bite_first, cut, bite_last, wound.edges, wound.controls);
  const int n = model.node_count;
  wound.arc.assign(n, 0.0);
  for (int i = 1; i < n; ++i) wound.arc[i] = wound.arc[i - 1] + model.link_rest_length[i - 1];
  wound.touching = 1.1 * model.diameter;
  return wound;
}

// The knot's loop: the thread between where the standing parts enter the knot and the bite (m of
// rest length), and whether a contact on each side closes it.
struct LoopLength {
  double length = 0;
  bool closed = false;
};

LoopLength loop_length(const physics::Simulator& sim, const physics::ThreadModel& model, const WoundPull& wound) {
  const KnotEntries e = knot_entries(sim.contacts(), wound.arc, model.link_rest_length, wound.bite_first, wound.bite_last, wound.touching);
  return {(wound.arc[wound.bite_first] - e.near) + (e.far - wound.arc[wound.bite_last]), e.both};
}

KnotType classified_type(const physics::Simulator& sim, const physics::ThreadState& state) {
  std::vector<std::pair<int, int>> pairs;
  for (const auto& c : sim.contacts()) pairs.emplace_back(c.link_a, c.link_b);
  return topology::classify_knot(state.position, pairs).type;
}

// The ramp: the edges pulled apart by a force rising to the peak, the slip, the edges' pull and
// their opening sampled on the way, until the peak, a fault or a break. `as_tied`: the loop before
// the knot was set.
void pull_ramp(physics::Simulator& sim, physics::ThreadState& state, WoundPull& wound, const LoopLength& as_tied,
               const physics::ThreadModel& model, const SecurityPull& pull, double dt, SecurityResult& out) {
  const long steps = std::max(1L, std::lround(pull.ramp_time / dt));
  const long sample_every = std::max(1L, std::lround(pull.sample_interval / dt));
  const long classify_every = std::max(1L, std::lround(pull.classify_interval / dt));
  double loop_at_start = 0;
  for (long k = 1; k <= steps; ++k) {
    const double force = pull.peak_force * static_cast<double>(k) / static_cast<double>(steps);
    move_edges(wound.edges, wound.controls, force, pull, dt);
    if (sim.step(state, wound.controls, dt).status != physics::StepStatus::Ok) {
      out.completed = false;
      break;
    }
    read_edge_pulls(wound.edges, sim.control_forces());
    out.peak_tension = std::max(out.peak_tension, max_link_tension(model, state));
    if (state.parted.size() > wound.parted_before) {
      out.broke = true;
      out.break_force = force;
      if (out.failure_force < 0) out.failure_force = force;
    }
    const LoopLength loop = loop_length(sim, model, wound);
    // Slip counts from the ramp's start; from the loop as tied when the setting already let the
    // knot go (no contact left on a side); and when not even that was closed by a contact, all
    // the thread outside the bite is slip.
    if (k == 1) loop_at_start = loop.closed ? loop.length : as_tied.closed ? as_tied.length : 0.0;
    out.slip = loop.length - loop_at_start;
    if (out.slip > pull.slip_tolerance && out.failure_force < 0) out.failure_force = force;
    if (k % sample_every == 0 || k == steps || out.broke) {
      const std::array<WoundEdge, 2>& edges = wound.edges;
      out.curve.push_back({force, out.slip, 0.5 * (edges[0].pull + edges[1].pull), edges[0].opening + edges[1].opening});
    }
    if (out.broke) break;
    // Pulled on after it came apart: the slip then reaches the whole ears.
    if (!out.untied && k % classify_every == 0 && k < steps && classified_type(sim, state) == KnotType::kUnknot) {
      out.untied = true;
      if (out.failure_force < 0) out.failure_force = force;
    }
  }
}

// The knot as the pull left it: its type, whether it came apart, the strands' stretch, and held.
void read_pulled_knot(const physics::Simulator& sim, const physics::ThreadState& state, const WoundPull& wound,
                      const physics::ThreadModel& model, const SecurityPull& pull, SecurityResult& out) {
  out.type_after = classified_type(sim, state);
  out.untied = out.untied || out.type_after == KnotType::kUnknot;
  if (out.untied && out.failure_force < 0) out.failure_force = out.curve.empty() ? 0.0 : out.curve.back().force;
  out.elastic_stretch = strand_stretch(model, state, 0, wound.bite_first) + strand_stretch(model, state, wound.bite_last, model.node_count - 1);
  out.held = out.completed && !out.broke && !out.untied && out.slip <= pull.slip_tolerance;
}


}  // namespace

double strand_stretch(const physics::ThreadModel& model, const physics::ThreadState& state, int first, int last) {
  double stretch = 0;
  for (int link = first; link < last; ++link) {
    if (!state.intact(link)) continue;
    stretch += (state.position[link + 1] - state.position[link]).norm() - model.link_rest_length[link];
  }
  return stretch;
}

std::pair<int, int> find_bite(const engine::Scene& scene, const physics::ThreadState& state) {
  int first = -1, last = -1;
  for (const auto& c : scene.controls) {
    if (c.kind != engine::SceneControl::Kind::Pinned) continue;
    first = first < 0 ? c.node : std::min(first, c.node);
    last = std::max(last, c.node);
  }
  if (first >= 0 && last > first) return {first, last};
  // A stitched pad: the thread between the punctures runs inside the pad (the tissue bridge).
  if (!scene.environment || !scene.environment->pad || !scene.environment->pad->mesh_file.empty()) return {-1, -1};
  const physics::PadDefinition& pad = *scene.environment->pad;
  const auto inside = [&](const Vec3& p) { return ((p - pad.centre).cwiseAbs() - 0.5 * pad.size).maxCoeff() < 0; };
  std::pair<int, int> best{-1, -1};
  for (int i = 0; i < state.node_count();) {
    if (!inside(state.position[i])) {
      ++i;
      continue;
    }
    int j = i;
    while (j + 1 < state.node_count() && inside(state.position[j + 1])) ++j;
    if (j - i > best.second - best.first) best = {i, j};
    i = j + 1;
  }
  return best.second > best.first ? best : std::pair{-1, -1};
}

SecurityResult knot_security(const engine::Scene& scene, const physics::ThreadState& start, const SecurityPull& pull) {
  SecurityResult out;
  out.peak_force = pull.peak_force;
  const double cpu_start = thread_cpu_seconds();
  const auto [bite_first, bite_last] = find_bite(scene, start);
  if (bite_first < 0 || bite_last - bite_first < 3) {
    out.bite_found = false;
    out.completed = false;
    return out;
  }
  const physics::ThreadModel& model = scene.model;
  physics::ThreadState state = start;
  WoundPull wound = open_pull(model, state, bite_first, bite_last);
  physics::Simulator sim(model, scene.options);
  // The loop as tied (one step with the wound held shut gives the contacts), then set.
  out.completed = sim.step(state, wound.controls, scene.dt).status == physics::StepStatus::Ok;
  const LoopLength as_tied = loop_length(sim, model, wound);
  if (out.completed && pull.set_force > 0 && pull.set_time > 0) out.completed = set_knot(sim, state, wound.controls, pull, scene.dt);
  if (out.completed) pull_ramp(sim, state, wound, as_tied, model, pull, scene.dt, out);
  read_pulled_knot(sim, state, wound, model, pull, out);
  out.cpu_seconds = thread_cpu_seconds() - cpu_start;
  return out;
}

}  // namespace lapknot::training
