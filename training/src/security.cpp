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
  const int n = model.node_count;
  physics::ThreadState state = start;
  const int cut = open_wound(state, bite_first, bite_last);
  const std::size_t parted_before = state.parted.size();
  std::array<WoundEdge, 2> edges;
  std::vector<physics::ControlNode> controls;
  make_edges(state, bite_first, cut, bite_last, edges, controls);

  std::vector<double> arc(n, 0.0);
  for (int i = 1; i < n; ++i) arc[i] = arc[i - 1] + model.link_rest_length[i - 1];
  const double touching = 1.1 * model.diameter;

  physics::Simulator sim(model, scene.options);
  const long steps = std::max(1L, std::lround(pull.ramp_time / scene.dt));
  const long sample_every = std::max(1L, std::lround(pull.sample_interval / scene.dt));
  const long classify_every = std::max(1L, std::lround(pull.classify_interval / scene.dt));
  double loop_at_start = 0;
  const auto pairs_now = [&] {
    std::vector<std::pair<int, int>> pairs;
    for (const auto& c : sim.contacts()) pairs.emplace_back(c.link_a, c.link_b);
    return pairs;
  };
  const auto loop_length = [&] {
    const KnotEntries e = knot_entries(sim.contacts(), arc, model.link_rest_length, bite_first, bite_last, touching);
    return std::pair{(arc[bite_first] - e.near) + (e.far - arc[bite_last]), e.both};
  };
  // The loop as tied (one step with the wound held shut gives the contacts), then set.
  out.completed = sim.step(state, controls, scene.dt).status == physics::StepStatus::Ok;
  const auto [loop_as_tied, closed_as_tied] = loop_length();
  if (out.completed && pull.set_force > 0 && pull.set_time > 0) out.completed = set_knot(sim, state, controls, pull, scene.dt);
  for (long k = 1; k <= steps && out.completed; ++k) {
    const double force = pull.peak_force * static_cast<double>(k) / static_cast<double>(steps);
    move_edges(edges, controls, force, pull, scene.dt);
    if (sim.step(state, controls, scene.dt).status != physics::StepStatus::Ok) {
      out.completed = false;
      break;
    }
    read_edge_pulls(edges, sim.control_forces());
    out.peak_tension = std::max(out.peak_tension, max_link_tension(model, state));
    if (state.parted.size() > parted_before) {
      out.broke = true;
      out.break_force = force;
      if (out.failure_force < 0) out.failure_force = force;
    }
    const auto [loop, closed] = loop_length();
    // Slip counts from the ramp's start; from the loop as tied when the setting already let the
    // knot go (no contact left on a side); and when not even that was closed by a contact, all
    // the thread outside the bite is slip.
    if (k == 1) loop_at_start = closed ? loop : closed_as_tied ? loop_as_tied : 0.0;
    out.slip = loop - loop_at_start;
    if (out.slip > pull.slip_tolerance && out.failure_force < 0) out.failure_force = force;
    if (k % sample_every == 0 || k == steps || out.broke) {
      out.curve.push_back({force, out.slip, 0.5 * (edges[0].pull + edges[1].pull), edges[0].opening + edges[1].opening});
    }
    if (out.broke) break;
    // Pulled on after it came apart: the slip then reaches the whole ears.
    if (!out.untied && k % classify_every == 0 && k < steps &&
        topology::classify_knot(state.position, pairs_now()).type == KnotType::kUnknot) {
      out.untied = true;
      if (out.failure_force < 0) out.failure_force = force;
    }
  }
  const auto report = topology::classify_knot(state.position, pairs_now());
  out.type_after = report.type;
  out.untied = out.untied || report.type == KnotType::kUnknot;
  if (out.untied && out.failure_force < 0) out.failure_force = out.curve.empty() ? 0.0 : out.curve.back().force;
  out.elastic_stretch = strand_stretch(model, state, 0, bite_first) + strand_stretch(model, state, bite_last, n - 1);
  out.held = out.completed && !out.broke && !out.untied && out.slip <= pull.slip_tolerance;
  out.cpu_seconds = thread_cpu_seconds() - cpu_start;
  return out;
}

}  // namespace lapknot::training
