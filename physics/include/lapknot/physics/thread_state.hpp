#pragma once
// Per-step state of a thread: what changes in time (MuJoCo's mjData role, without the scratch).
#include <Eigen/Core>
#include <algorithm>
#include <span>
#include <utility>
#include <vector>

#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

struct ThreadState {
  double time = 0;                  // s
  std::vector<Vec3> position;       // node_count, m, world frame
  std::vector<Vec3> velocity;       // node_count, m/s
  std::vector<double> torsion;      // node_count, rad (q_i of the paper)
  std::vector<double> torsion_rate; // node_count, rad/s
  // Links that have parted (Simulator: a link pulled past the thread's breaking load), ascending;
  // empty while the thread is whole. A parted link joins nothing: no stretch, bend, twist, damping
  // or contact acts across it, so the thread is two (or more) pieces, each simulated on.
  std::vector<int> parted;
  // Completed steps in a row that ended with some whole link past the breaking load (Simulator:
  // a link parts when this reaches SimulatorOptions::breakage_steps).
  int overload_steps = 0;

  int node_count() const { return static_cast<int>(position.size()); }
  bool intact(int link) const { return parted.empty() || !std::binary_search(parted.begin(), parted.end(), link); }
  // The pieces as node ranges [first, last], in order along the thread.
  std::vector<std::pair<int, int>> pieces() const;
};

// Nodes placed along a straight segment from `start` in direction `direction` at the rest lengths.
ThreadState make_straight_state(const ThreadModel& model, const Vec3& start, const Vec3& direction);
// Nodes placed along a polyline at arc-length spacing equal to the rest lengths. The polyline must
// be at least as long as the thread. Throws std::invalid_argument otherwise.
ThreadState make_state_along(const ThreadModel& model, std::span<const Vec3> polyline);

struct EnergyBreakdown {
  double kinetic = 0, stretch = 0, bend = 0, twist = 0, gravity = 0, contact = 0;
  double total() const { return kinetic + stretch + bend + twist + gravity + contact; }
};
// Energy of the enabled terms except contact (gravity potential is -m g.x). Contact energy needs the
// collision pairs: Simulator::contact_energy().
EnergyBreakdown compute_energy(const ThreadModel& model, const ThreadState& state);

}  // namespace lapknot::physics
