// Virtual coupling (physics/coupling.hpp): equilibrium, the critically damped step response, the
// implicit bound that keeps a stiff load from making the coupled point oscillate, and undo.
#include <gtest/gtest.h>

#include <cmath>

#include "lapknot/physics/coupling.hpp"

using namespace lapknot::physics;

namespace {
const CouplingParams kTool{3000, 2 * std::sqrt(3000 * 0.05), 0.05};  // critical damping
}  // namespace

TEST(Coupling, SettlesWhereTheSpringCarriesTheLoadAndTheHandFeelsIt) {
  Coupling c(kTool);
  c.reset(Vec3::Zero());
  const Vec3 handle(0.01, 0, 0), load(0, 0, -3.0);  // a 3 N pull downwards
  for (int k = 0; k < 2000; ++k) c.advance(handle, Vec3::Zero(), load, 0, 1e-3);
  // k (x_h - x) + F = 0: the point hangs F / k = 1 mm below the handle.
  EXPECT_NEAR((c.position() - (handle + load / kTool.stiffness)).norm(), 0, 1e-12);
  EXPECT_NEAR((c.force_on_handle(handle, Vec3::Zero()) - load).norm(), 0, 1e-9);
}

TEST(Coupling, StepResponseIsTheCriticallyDampedOne) {
  // x(t) = d (1 - (1 + w t) e^{-w t}), w = sqrt(k / m), for a handle stepped by d at t = 0. The
  // scheme is first order: at dt = 10 us (w dt = 0.0024) it is within 0.5% of the step.
  Coupling c(kTool);
  c.reset(Vec3::Zero());
  const double d = 2e-3, w = std::sqrt(kTool.stiffness / kTool.mass), dt = 1e-5;
  double worst = 0;
  for (int k = 1; k <= 6000; ++k) {
    c.advance(Vec3(d, 0, 0), Vec3::Zero(), Vec3::Zero(), 0, dt);
    const double t = k * dt, exact = d * (1 - (1 + w * t) * std::exp(-w * t));
    worst = std::max(worst, std::abs(c.position().x() - exact));
  }
  EXPECT_LT(worst, 0.005 * d);
  EXPECT_NEAR(c.position().x(), d, 1e-4 * d);  // settled after 60 ms = 14.7 / w: (1 + 14.7) e^-14.7 = 7e-6
}

namespace {
// The point pressed against a stiff wall at x = 0 (a load computed from the last step, as the world
// gives it) by a handle 5 mm inside the wall; returns the largest |x| over the last 100 steps.
double against_wall(double wall_stiffness, double bound) {
  Coupling c(kTool);
  c.reset(Vec3::Zero());
  double late = 0;
  for (int k = 0; k < 600; ++k) {
    const double x = c.position().x();
    const Vec3 load(x > 0 ? -wall_stiffness * x : 0.0, 0, 0);
    c.advance(Vec3(5e-3, 0, 0), Vec3::Zero(), load, bound, 1e-3);
    if (!std::isfinite(c.position().x())) return INFINITY;
    if (k >= 500) late = std::max(late, std::abs(c.position().x()));
  }
  return late;
}
}  // namespace

TEST(Coupling, AStiffLoadIsStableOnlyWithItsStiffnessInTheImplicitStep) {
  // A 1e6 N/m wall (a taut thread's link is ~1e5 N/m): w dt = sqrt(1e6 / 0.05) 1e-3 = 4.5, far
  // past any explicit limit. With the bound the point rests at the wall's equilibrium,
  // k_c 5 mm / (k_c + k_w) = 15 um; without it the lagged wall force throws it about.
  const double equilibrium = kTool.stiffness * 5e-3 / (kTool.stiffness + 1e6);
  EXPECT_NEAR(against_wall(1e6, 1e6), equilibrium, 0.01 * equilibrium);
  EXPECT_GT(against_wall(1e6, 0), 10 * equilibrium);
}

TEST(Coupling, UndoReturnsToTheStartOfTheLastStep) {
  Coupling c(kTool);
  c.reset(Vec3(1, 2, 3));
  c.advance(Vec3(1.01, 2, 3), Vec3(0.1, 0, 0), Vec3::Zero(), 0, 1e-3);
  const Vec3 x = c.position(), v = c.velocity();
  c.advance(Vec3(1.02, 2, 3), Vec3(0.1, 0, 0), Vec3(0, 5, 0), 0, 1e-3);
  c.undo();
  EXPECT_EQ(c.position(), x);
  EXPECT_EQ(c.velocity(), v);
}
