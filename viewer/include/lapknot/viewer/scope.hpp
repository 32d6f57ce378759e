#pragma once
// The laparoscope as a trainee has it: a rigid scope through a camera port (a trocar between and
// behind the two instrument ports, on the trainee's side), its lens angled 30 degrees off the shaft.
// Like a real scope in a trocar it pivots about the port (orbit), slides in and out along its shaft
// (insert / withdraw), and its angled view turns about the shaft when the light post is rotated.
// GL-free: the pose gives a CameraSpec for the renderer.
#include <Eigen/Core>

#include "lapknot/engine/snapshot.hpp"
#include "lapknot/viewer/camera.hpp"
#include "lapknot/viewer/input.hpp"

namespace lapknot::viewer {

inline constexpr double kScopeAngleDeg = 30;       // the common laparoscope for suturing
inline constexpr double kScopeFovDeg = 70;
inline constexpr double kScopeMinDepth = 0.005;    // m beyond the port: the lens just inside
inline constexpr double kScopeMaxDepth = 0.15;
// Without instrument ports: a camera port 7 cm behind (-y) and 10 cm above the pad centre, the
// usual place of the umbilical port relative to a box trainer's target.
inline const Eigen::Vector3d kDefaultScopePortOffset{0, -0.07, 0.10};
// The camera port relative to the instrument ports: midway between them, 5 cm further from the
// target horizontally (on the ports' side, where the trainee stands; -y when the ports stand right
// above it) and 2 cm higher, so the instruments come in from left and right of the view.
inline constexpr double kScopePortBehind = 0.05, kScopePortAbove = 0.02;
inline constexpr double kDefaultScopeDepth = 0.06;  // m inserted beyond the port

struct ScopePose {
  Eigen::Vector3d port = kDefaultScopePortOffset;  // the pivot (world, m): fixed while orbiting
  double yaw = 0;    // rad about +z of the shaft's horizontal heading; 0 points along +y
  double pitch = 0;  // rad below horizontal of the shaft
  double depth = kDefaultScopeDepth;  // m, lens distance from the port along the shaft
  double lens_roll = 0;  // rad about the shaft; 0 turns the 30-degree view downwards
  double angle_deg = kScopeAngleDeg;
  double fov_y_deg = kScopeFovDeg;
};

Eigen::Vector3d scope_shaft(const ScopePose& pose);           // unit, from the port into the body
Eigen::Vector3d scope_lens(const ScopePose& pose);            // the lens position (camera eye)
Eigen::Vector3d scope_view_direction(const ScopePose& pose);  // unit, angle_deg off the shaft
CameraSpec scope_camera(const ScopePose& pose);

// Aims a scope at `port` so that its view (lens roll 0, `depth` inserted) passes through `target`.
ScopePose aim_scope(const Eigen::Vector3d& port, const Eigen::Vector3d& target, double depth = kDefaultScopeDepth);

// The camera port for a snapshot: behind and between its instruments' trocar pivots when both
// are present (kScopePortBehind, kScopePortAbove), else kDefaultScopePortOffset from the target. The target is the pad centre, else
// the thread's centre, else the origin.
Eigen::Vector3d scope_target(const engine::Snapshot& snapshot);
Eigen::Vector3d scope_port(const engine::Snapshot& snapshot);
ScopePose default_scope(const engine::Snapshot& snapshot);

// Mouse and keys on the scope: dragging (left button when the mouse does not drive an instrument,
// else the middle button) orbits about the port, the wheel (with the middle button held when the
// mouse drives an instrument) inserts or withdraws, R / F turn the angled view about the shaft.
struct ScopeControlsSpec {
  double orbit_rad_per_px = 0.004;
  double depth_m_per_step = 0.005;
  double lens_rate_rad_per_s = 1.5;
  double max_pitch_rad = 1.45;  // below horizontal; -0.3 above it
  double min_pitch_rad = -0.3;
};

class ScopeControls {
 public:
  // Unplaced: the live view places it by default_scope() of the first snapshot it receives.
  ScopeControls() = default;
  explicit ScopeControls(ScopePose pose, ScopeControlsSpec spec = {}) : pose_(pose), spec_(spec), placed_(true) {}
  void place(const ScopePose& pose) {
    pose_ = pose;
    placed_ = true;
  }
  bool placed() const { return placed_; }
  void update(const KeyStates& keys, const MouseState& mouse, double dt, bool mouse_drives_instrument);
  const ScopePose& pose() const { return pose_; }
  CameraSpec camera() const { return scope_camera(pose_); }

 private:
  ScopePose pose_;
  ScopeControlsSpec spec_;
  bool placed_ = false;
};

}  // namespace lapknot::viewer
