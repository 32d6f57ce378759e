#pragma once
// Virtual coupling (Colgate, Stanley & Brown 1995; Adams & Hannaford 1999; ../shared/docs/domain.md
// section 7): the device moves a handle, and the simulated point (an instrument's tip, or a held
// thread node's proxy) follows it through a spring-damper while the world pulls on it. The hand
// feels the coupling force, never the world's own stiffness, so the haptic loop stays passive
// however stiff the thread; and the world never sees a position it cannot follow, so a person's
// hand that is 1 mm off a tight knot pulls it with stiffness x 1 mm, not with the thread's own
// stiffness.
//
// One step (dt) of the point, mass m, pulled by the coupling k (x_h - x) + c (v_h - v) and by the
// load F the world put on it in the last step:
//   (m + dt c + dt^2 K) dv = dt (k (x_h - x) + c (v_h - v) + F) - dt^2 K v,   x += dt (v + dv)
// K = k + k_load, with k_load an upper bound of the load's stiffness: linearly implicit in the
// coupling and in the load, so a taut thread cannot make the point oscillate (the load itself is
// from the last step: the world and the point are a step apart).
#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

struct CouplingParams {
  double stiffness = 300;  // N/m
  double damping = 6;      // N s/m
  double mass = 0.03;      // kg: the inertia the coupling moves
};

class Coupling {
 public:
  explicit Coupling(CouplingParams params = {}) : params_(params) {}

  const CouplingParams& params() const { return params_; }
  // At rest at `position` (a grasp, the first pose of a device).
  void reset(const Vec3& position);
  void advance(const Vec3& handle, const Vec3& handle_velocity, const Vec3& load, double load_stiffness, double dt);
  // Back to where the last advance() started (the world did not take the step).
  void undo();

  const Vec3& position() const { return position_; }
  const Vec3& velocity() const { return velocity_; }
  const Vec3& before() const { return before_; }  // position at the start of the last advance()
  // The coupling force on the handle: what the hand feels (N, world frame).
  Vec3 force_on_handle(const Vec3& handle, const Vec3& handle_velocity) const;

 private:
  CouplingParams params_;
  Vec3 position_ = Vec3::Zero(), velocity_ = Vec3::Zero();
  Vec3 before_ = Vec3::Zero(), velocity_before_ = Vec3::Zero();
};

}  // namespace lapknot::physics
