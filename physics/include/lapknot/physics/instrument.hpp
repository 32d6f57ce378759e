#pragma once
// A laparoscopic instrument: a 5 mm shaft through a fixed trocar pivot, with two jaws hinged at the
// tip (physics knows nothing of devices: the caller poses it every tick).
//
// Frames. `direction` d is the unit shaft axis from the pivot into the body. Roll 0 is the
// reference perpendicular e1 = normalise(z x d) (x x d when d is vertical), e2 = d x e1. The jaws
// open in the plane spanned by d and u = cos(roll) e1 + sin(roll) e2; w = d x u is the jaws' width
// direction. Each jaw is a capsule from the hinge (the tip point) to tip + jaw_length * j_k,
// j_k = cos(a) d +- sin(a) u, with the half-opening a = jaw_opening * max_half_angle.
#include <Eigen/Geometry>

#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

struct InstrumentGeometry {
  double shaft_radius = 2.5e-3;     // m (5 mm instruments)
  double shaft_length = 0.30;       // m of shaft behind the tip that can touch anything
  double jaw_length = 15e-3;        // m
  double jaw_radius = 1.0e-3;       // m, each jaw is a capsule of this radius
  double jaw_width = 4e-3;          // m, extent of the grasp volume across the jaw plane
  double max_half_angle = 0.52;     // rad, each jaw's angle from the axis when fully open (30 deg)
  double grasp_below = 0.15;        // jaw_opening under which the jaws hold what is between them
  double release_above = 0.30;      // jaw_opening over which they let go (hysteresis)
};

// The Xitact kinematics: everything the device reports, in the world frame.
struct TrocarPose {
  Vec3 pivot = Vec3::Zero();             // m, fixed trocar point
  Vec3 direction = Vec3(0, 0, -1);       // unit, from the pivot into the body
  double depth = 0.1;                    // m, pivot to tip
  double roll = 0;                       // rad about direction
  double jaw_opening = 0;                // 0 closed .. 1 open
};

// The numbers engine::InstrumentView needs (the lead maps them; physics does not include engine).
struct InstrumentReadout {
  Vec3 pivot = Vec3::Zero(), tip = Vec3::Zero(), direction = Vec3(0, 0, -1);
  double roll = 0, jaw_opening = 0, shaft_radius = 0, jaw_length = 0;
};

struct Segment {
  Vec3 a = Vec3::Zero(), b = Vec3::Zero();
};

class Instrument {
 public:
  explicit Instrument(InstrumentGeometry geometry = {}, TrocarPose pose = {});

  // Throws std::invalid_argument for a zero direction or an opening outside 0..1.
  void set_pose(const TrocarPose& pose);
  // Poses the tip directly: rotation's z column is the shaft direction, its x column the roll
  // reference after roll. The pivot is kept (only reported).
  void set_tip_pose(const Vec3& tip, const Eigen::Matrix3d& rotation, double jaw_opening);

  const InstrumentGeometry& geometry() const { return geometry_; }
  const TrocarPose& pose() const { return pose_; }
  Vec3 tip() const { return pose_.pivot + pose_.depth * pose_.direction; }
  const Vec3& direction() const { return pose_.direction; }
  Vec3 opening_axis() const;  // u
  Vec3 width_axis() const;    // w
  double half_angle() const { return pose_.jaw_opening * geometry_.max_half_angle; }
  // Tip frame: columns (u, w, d), origin at the tip. A grasped object is carried in it.
  Eigen::Isometry3d tip_frame() const;

  Segment shaft() const;          // axis of the shaft capsule (radius shaft_radius)
  Segment jaw(int side) const;    // side 0 or 1, axis of a jaw capsule (radius jaw_radius)
  // True when p lies in the space between the jaws (including the jaws' own thickness).
  bool between_jaws(const Vec3& p) const;
  // Gap between the jaws' inner faces at p's distance along the jaws (0 when touching).
  double inner_gap_at(const Vec3& p) const;

  InstrumentReadout readout() const;

 private:
  InstrumentGeometry geometry_;
  TrocarPose pose_;
  Vec3 reference_ = Vec3::UnitX();  // e1 (roll 0)
};

// Perpendicular unit vector used as the roll reference of a direction (e1 above).
Vec3 roll_reference(const Vec3& direction);

}  // namespace lapknot::physics
