#pragma once
// Knot security by physics (issue 22.4): the tied knot loaded as a closed wound loads it.
//
// The final thread state is re-simulated with the instruments gone and the tissue kept. The bite
// (the thread's passage through the tissue: the scene's pinned nodes, or for a stitched pad the
// nodes inside the pad) is cut at its middle into the two wound edges, each a rigid group of its
// pinned nodes. The knot is first set as a surgeon sets it (both ears pulled along their tails,
// the wound held shut, then let go): the ties leave their knots loose (contact forces ~0.01 N),
// and a loose knot is dragged open by any pull. A force that ramps from 0 to `peak_force` then
// pulls the edges apart along the line between them, as a wound that wants to gape pulls the two
// sides of the suture loop: each edge holds one standing part of the knot, the ears are free, and
// the whole wound force goes through the knot. Each edge moves under the ramp force against the thread's pull on its pinned nodes,
// overdamped (speed = unbalanced force / edge_damping, at most max_edge_speed): quasi-static while
// the knot holds, a run-away when it gives.
//
// Slip is measured along the strands, in the thread's material (rest-length) coordinate: where
// each standing part enters the knot is the nearest self-contact to the bite on that side; the
// loop's material length from one entry through the bite to the other grows exactly by the thread
// that passed through the knot. Being a material length, it holds no elastic stretch (that is
// reported apart, the loop's length beyond its rest length). A side with no contact left has let
// its whole ear through. A link past the breaking load parts (the simulator's breakage): the knot
// then failed by breakage, not slip. docs/metrics.md, "Knot security".
#include <string>
#include <utility>
#include <vector>

#include "lapknot/common/knot_type.hpp"
#include "lapknot/engine/scene.hpp"
#include "lapknot/physics/thread_state.hpp"

namespace lapknot::training {

struct SecurityPull {
  double peak_force = 15.0;         // N, the wound's pull at the ramp's end (3-0 nylon breaks at ~31 N)
  double ramp_time = 1.5;           // s, from 0 to peak_force, linearly
  double slip_tolerance = 1e-3;     // m, more slip than this is the knot giving way
  double edge_damping = 20.0;       // N s/m, of each wound edge's motion
  double max_edge_speed = 0.05;     // m/s
  double sample_interval = 0.05;    // s between points of the slip curve
  double classify_interval = 0.25;  // s between checks of the knot's type during the ramp
  double set_force = 2.0;           // N on each ear, for set_time, before the ramp (0: the knot as left)
  double set_time = 0.3;            // s
};

struct SecuritySample {
  double force = 0;         // N, the ramp's force on each wound edge
  double slip = 0;          // m, thread passed through the knot since the ramp began
  double edge_pull = 0;     // N, the thread's pull on the edges (mean of the two), against the ramp
  double opening = 0;       // m, how far the wound edges have moved apart
};

struct SecurityResult {
  double slip = 0;              // m, at the end of the pull
  bool untied = false;          // the knot came apart (unknot), during the ramp or at its end
  KnotType type_after = KnotType::kUnknot;  // classifier's name at the end
  bool completed = true;        // false when the physics stopped with a fault (reported, not hidden)
  bool bite_found = true;       // false: no bite in the scene, nothing to load the loop against
  bool broke = false;           // a link parted: the knot failed by breakage, not slip
  double break_force = -1;      // N, the ramp's force when it parted
  double failure_force = -1;    // N, the ramp's force when slip first passed the tolerance (or it broke or untied); -1 held
  bool held = false;            // to the ramp's end: within the tolerance, intact, still knotted
  double peak_force = 0;        // N, the ramp's end
  double elastic_stretch = 0;   // m, the loop's length beyond its rest length at the end
  double peak_tension = 0;      // N, the highest link tension seen during the pull
  double cpu_seconds = 0;       // process CPU time of the pull
  std::vector<SecuritySample> curve;
};

// The thread of [first, last] nodes' length beyond its rest length (m): its elastic stretch.
double strand_stretch(const physics::ThreadModel& model, const physics::ThreadState& state, int first, int last);

// The bite of a scene's thread in `state`: the scene's pinned nodes (first, last), or the longest
// run of nodes inside the environment's box pad; {-1, -1} when there is none.
std::pair<int, int> find_bite(const engine::Scene& scene, const physics::ThreadState& state);

SecurityResult knot_security(const engine::Scene& scene, const physics::ThreadState& state, const SecurityPull& pull = {});

}  // namespace lapknot::training
