#pragma once
// Per-step state of a thread: what changes in time (MuJoCo's mjData role, without the scratch).
#include <Eigen/Core>
#include <span>
#include <vector>

#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

struct ThreadState {
  double time = 0;                  // s
  std::vector<Vec3> position;       // node_count, m, world frame
  std::vector<Vec3> velocity;       // node_count, m/s
  std::vector<double> torsion;      // node_count, rad (q_i of the paper)
  std::vector<double> torsion_rate; // node_count, rad/s

  int node_count() const { return static_cast<int>(position.size()); }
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
