#pragma once
// Test-only: a knot in real 3-0 nylon pulled into its jam by its two ends and on to a set end
// tension (issue 30), checked at every accepted physics sub-step for a pass-through (the brute
// force check of tests/physics/crossing_check.hpp, independent of the simulator's own) and at
// every frame for its knot type (the Jones-polynomial classifier of assess/).
//
// The ends are pinned and driven apart along the line joining them, each at half the relative
// speed. The approach runs at 0.5 m/s until `approach_slack` of thread is left beyond the
// straight line between the ends (the loose knot's slack costs only time at the slow speeds);
// from there the pull runs at the test speed until the mean end tension reaches `target_tension`,
// and then both ends are held for `hold` seconds.
#include <chrono>
#include <string>
#include <vector>

#include "lapknot/topology/knot_classify.hpp"
#include "lapknot/physics/simulator.hpp"
#include "../physics/crossing_check.hpp"

namespace lapknot::knots_testing {

using physics::Vec3;

struct JamPull {
  std::vector<Vec3> polyline;       // the thread's start shape, m (at least as long as the thread)
  double link_length = 1.5e-3;      // m
  double speed = 0.5;               // m/s, relative speed of the ends through the jam
  double approach_slack = 0.03;     // m of slack left when the approach at 0.5 m/s ends
  double target_tension = 20;       // N
  double hold = 0.05;               // s
  double max_time = 6;              // s of simulated time, a bound in case the knot never jams
  double frame_interval = 2e-3;     // s between knot classifications
  double self_friction = 0;
  // Free: nothing holds the ends; the knot is left to spring open from its start for max_time.
  bool free = false;
  physics::SimulatorOptions options{};
};

struct JamOutcome {
  std::string start_type;           // the classifier's name for the start shape
  std::string end_type;
  int frames = 0;
  int frames_changed = 0;           // frames whose type differs from start_type
  double first_change_time = -1;    // s, or -1
  std::string first_change_type;
  int pass_throughs = 0;            // accepted sub-steps in which two links passed through each other
  double first_pass_through_time = -1;
  int pass_link_a = -1, pass_link_b = -1;
  bool fault = false;               // a step did not report Ok
  physics::StepReport fault_report;
  double fault_time = -1;
  bool reached_target = false;
  double peak_tension = 0;          // N, mean of the two ends' pull
  double max_strain = 0;
  double min_gap = 1;               // m, smallest centre-line distance the simulator reported
  double slack_at_target = 0;       // m of thread beyond the ends' distance when the target was reached
  double simulated = 0;             // s
  long substeps = 0;
  double wall_seconds = 0;
};

inline JamOutcome pull_into_jam(const JamPull& spec) {
  physics::ThreadMaterial material;
  double polyline_length = 0;
  for (std::size_t k = 1; k < spec.polyline.size(); ++k) polyline_length += (spec.polyline[k] - spec.polyline[k - 1]).norm();
  material.node_count = static_cast<int>(polyline_length / spec.link_length) + 1;
  material.length = spec.link_length * (material.node_count - 1);
  material.self_friction = spec.self_friction;
  physics::ThreadModel model = physics::make_model(material);
  model.gravity = Vec3::Zero();
  physics::ThreadState state = physics::make_state_along(model, spec.polyline);
  physics::Simulator sim(model, spec.options);
  const int n = model.node_count;
  const double length = model.total_length();

  JamOutcome out;
  auto type_of = [](const std::vector<Vec3>& points) { return std::string(to_string(topology::classify_knot(points).type)); };
  out.start_type = type_of(state.position);

  std::vector<Vec3> previous = state.position, step_start = state.position;
  long retries_seen = 0;
  sim.set_substep_observer([&](const physics::ThreadState& s) {
    // A step retried after a failure starts again from the step's start: the sub-steps of the
    // failed attempt were undone, so this one moves from there.
    if (sim.profile().retries != retries_seen) {
      retries_seen = sim.profile().retries;
      previous = step_start;
    }
    const auto found = physics::testing::find_pass_through(previous, s.position);
    if (found.found()) {
      if (out.pass_throughs == 0) {
        out.first_pass_through_time = s.time;
        out.pass_link_a = found.link_a;
        out.pass_link_b = found.link_b;
      }
      ++out.pass_throughs;
    }
    previous = s.position;
  });

  const Vec3 start0 = state.position[0], start1 = state.position[n - 1];
  const Vec3 apart = (start0 - start1).normalized();  // end 0 moves along +apart, end n-1 along -apart
  std::vector<physics::ControlNode> controls(spec.free ? 0 : 2);
  if (!spec.free) {
    controls[0].node = 0;
    controls[0].position = start0;
    controls[1].node = n - 1;
    controls[1].position = start1;
  }

  const double dt = 1e-3;
  const double fast = 0.5;
  double separation = (start0 - start1).norm();
  double hold_until = -1;
  double next_frame = 0;
  const auto wall_start = std::chrono::steady_clock::now();
  while (state.time < spec.max_time) {
    const bool holding = hold_until >= 0;
    if (!holding && !spec.free) {
      const double speed = length - separation > spec.approach_slack ? fast : spec.speed;
      separation += speed * dt;
      controls[0].position += (0.5 * speed * dt) * apart;
      controls[1].position -= (0.5 * speed * dt) * apart;
    }
    previous = step_start = state.position;
    const physics::StepReport report = sim.step(state, controls, dt);
    out.substeps += sim.last_substeps();
    if (report.status != physics::StepStatus::Ok) {
      out.fault = true;
      out.fault_report = report;
      out.fault_time = state.time;
      break;
    }
    out.max_strain = std::max(out.max_strain, sim.max_strain());
    out.min_gap = std::min(out.min_gap, sim.min_link_distance());
    const auto forces = sim.control_forces();
    const double tension = spec.free ? 0.0 : 0.5 * (-forces[0].dot(apart) + forces[1].dot(apart));
    out.peak_tension = std::max(out.peak_tension, tension);
    if (!holding && !spec.free && tension >= spec.target_tension) {
      out.reached_target = true;
      out.slack_at_target = length - separation;
      hold_until = state.time + spec.hold;
    }
    if (state.time >= next_frame - 1e-12) {
      next_frame += spec.frame_interval;
      const std::string type = type_of(state.position);
      ++out.frames;
      if (type != out.start_type) {
        if (out.frames_changed == 0) {
          out.first_change_time = state.time;
          out.first_change_type = type;
        }
        ++out.frames_changed;
      }
    }
    if (holding && state.time >= hold_until) break;
  }
  out.end_type = type_of(state.position);
  out.simulated = state.time;
  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return out;
}

}  // namespace lapknot::knots_testing
