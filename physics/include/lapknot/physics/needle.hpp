#pragma once
// A curved suture needle as a rigid body (paper section II.B): a circular arc of wire with its
// swage end tied to node 0 of the thread.
//
// Body frame: origin at the centre of mass, the arc in the body x-y plane. The arc's circle has
// radius rho = chord / (2 sin(alpha / 2)), alpha = 3/4 pi (3/8 circle) or pi (1/2 circle); the
// swage is at polar angle -alpha/2 and the tip at +alpha/2 about the circle centre.
#include <Eigen/Geometry>
#include <vector>

#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

struct NeedleDefinition {
  double circle_fraction = 0.375;   // 0.375 (3/8) or 0.5 (1/2)
  double chord = 22e-3;             // m, swage to tip (an SH-type needle is ~22 mm)
  double wire_diameter = 0.4e-3;    // m
  double mass = 6e-5;               // kg
  double damping_rate = 5;          // 1/s, linear and angular (fluid around the needle)
  double contact_stiffness = 2e3;   // N/m per contact sample
  double friction = 0.3;            // Coulomb coefficient against the pad
};

struct NeedleShape {
  double radius = 0;                 // m, of the arc's circle
  double arc_angle = 0;              // rad
  std::vector<Vec3> samples;         // body frame, swage first, tip last
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // kg m^2, about the centre of mass
  Vec3 swage() const { return samples.front(); }
  Vec3 tip() const { return samples.back(); }
};

// Throws std::invalid_argument for a fraction other than 3/8 or 1/2, or non-positive sizes.
NeedleShape make_needle_shape(const NeedleDefinition& definition, int samples = 33);

struct NeedleState {
  Vec3 position = Vec3::Zero();                            // centre of mass, world (m)
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Vec3 velocity = Vec3::Zero();                            // m/s
  Vec3 angular_velocity = Vec3::Zero();                    // rad/s, world frame
  Eigen::Isometry3d pose() const {
    Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
    x.linear() = orientation.toRotationMatrix();
    x.translation() = position;
    return x;
  }
};

// One spring-damper acting at a point of the needle (thread attachment, contact): world-frame
// force at the start of the step and its stiffness and damping for the implicit solve.
struct PointLoad {
  Vec3 point = Vec3::Zero();        // world
  Vec3 force = Vec3::Zero();        // N
  Eigen::Matrix3d stiffness = Eigen::Matrix3d::Zero();  // N/m
  Eigen::Matrix3d damping = Eigen::Matrix3d::Zero();    // N s/m
};

// The free needle's rotation about its swage, which is node 0 of the thread: the swage's
// translation is integrated by the thread's own implicit solve (the needle's mass is added to node
// 0 there), so only the turn is left here. Linearised backward Euler on omega:
//   (I_s (1 + h d) + sum J^T (h C + h^2 K) J) dw = h (tau - h sum J^T K J w),   J = -[r]x
// with I_s the inertia about the swage, tau the torque of the loads and of the weight in the
// swage's accelerating frame, m r_c x (g - a_swage). Gyroscopic terms are dropped (the needle
// turns slowly compared with 1 / dt). Moves position so that the swage stays where it was.
void rotate_needle(NeedleState& state, const NeedleShape& shape, double mass, double damping_rate,
                   const Vec3& apparent_gravity, const std::vector<PointLoad>& loads, double h);

}  // namespace lapknot::physics
