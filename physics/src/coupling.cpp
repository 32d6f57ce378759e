#include "lapknot/physics/coupling.hpp"

namespace lapknot::physics {

void Coupling::reset(const Vec3& position) {
  position_ = before_ = position;
  velocity_.setZero();
  velocity_before_.setZero();
}

void Coupling::advance(const Vec3& handle, const Vec3& handle_velocity, const Vec3& load, double load_stiffness,
                       double dt) {
  const CouplingParams& c = params_;
  const double k = c.stiffness + load_stiffness;
  const Vec3 force = c.stiffness * (handle - position_) + c.damping * (handle_velocity - velocity_) + load;
  const Vec3 dv = (dt * force - dt * dt * k * velocity_) / (c.mass + dt * c.damping + dt * dt * k);
  before_ = position_;
  velocity_before_ = velocity_;
  velocity_ += dv;
  position_ += dt * velocity_;
}

void Coupling::undo() {
  position_ = before_;
  velocity_ = velocity_before_;
}

Vec3 Coupling::force_on_handle(const Vec3& handle, const Vec3& handle_velocity) const {
  return params_.stiffness * (position_ - handle) + params_.damping * (velocity_ - handle_velocity);
}

}  // namespace lapknot::physics
