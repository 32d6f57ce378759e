#pragma once
// Force terms of the thread, as small stateless kernels (style rule 3).
//
// Each conservative term has an energy, its exact gradient (the force is minus it) and a positive
// semi-definite stiffness approximation used by the implicit integrator. Tests compare gradients
// with finite differences of the energy. Where the paper gives a formula that is not the gradient
// of any energy (its eq. 6 scales the bending direction by the angle, not by the angle's gradient),
// we keep the paper's structure (an angular spring per node, a force along u x (u x u')) but use the
// energy-consistent magnitude, so that energy is conserved without damping.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace lapknot::physics::forces {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// ---- Stretch and compression, eq. (5): E = 1/2 k (l - r)^2 per link --------------------------
struct StretchResult {
  Vec3 force_on_b;  // force on the link's end node b; the start node a gets minus this
  Mat3 stiffness;   // PSD d^2E/dx_b^2 (d^2E/dx_a dx_b = -stiffness)
  double energy;
};

inline StretchResult stretch(const Vec3& xa, const Vec3& xb, double rest_length, double k) {
  const Vec3 u = xb - xa;
  const double l = u.norm();
  const Vec3 dir = u / l;
  const double extension = l - rest_length;
  StretchResult r;
  r.force_on_b = -k * extension * dir;
  r.energy = 0.5 * k * extension * extension;
  // Exact Hessian is k dir dir^T + k (1 - rest/l)(I - dir dir^T). The transverse part carries the
  // string tension (it sets a hanging thread's swing), but is negative under compression, so it is
  // clamped at zero to keep the implicit system positive definite.
  const double transverse = std::max(0.0, k * extension / l);
  r.stiffness = (k - transverse) * dir * dir.transpose() + transverse * Mat3::Identity();
  return r;
}

// ---- Bending, eq. (6): an angular spring at interior node i between links a = x_i - x_{i-1}
// and b = x_{i+1} - x_i. E = k (1 - cos angle) = k/2 |a/|a| - b/|b||^2, which is k angle^2 / 2 for
// small angles. With residual r = a^ - b^ and its Jacobian J = [-P_a/|a|, P_a/|a| + P_b/|b|,
// -P_b/|b|] (P = I - d d^T), the gradient is k J^T r and the Gauss-Newton stiffness k J^T J is PSD
// and full rank across the thread even when it is straight (where the exact Hessian of a
// function of the angle alone would be singular).
struct BendResult {
  Vec3 force[3];       // on nodes i-1, i, i+1
  Mat3 jacobian[3];    // J blocks; the stiffness block (m, n) is k * J_m^T J_n
  double energy;
};

inline BendResult bend(const Vec3& x0, const Vec3& x1, const Vec3& x2, double k) {
  const Vec3 a = x1 - x0, b = x2 - x1;
  const double la = a.norm(), lb = b.norm();
  const Vec3 da = a / la, db = b / lb;
  const Mat3 pa = (Mat3::Identity() - da * da.transpose()) / la;
  const Mat3 pb = (Mat3::Identity() - db * db.transpose()) / lb;
  const Vec3 residual = da - db;
  BendResult r;
  r.jacobian[0] = -pa;
  r.jacobian[1] = pa + pb;
  r.jacobian[2] = -pb;
  for (int m = 0; m < 3; ++m) r.force[m] = -k * (r.jacobian[m].transpose() * residual);
  r.energy = 0.5 * k * residual.squaredNorm();
  return r;
}

// ---- Torsion, eq. (7): tau = k (q_b - q_a) per link; E = 1/2 k (q_b - q_a)^2 -------------------
inline double torsion_torque_on_a(double qa, double qb, double k) { return k * (qb - qa); }

// ---- Twisting force, eq. (8): torsion of a link pushes the node before the bend out of the
// bending plane. F = (k_t * twist / l) * sin(bend angle) * unit(u_next x u). The paper applies it to
// node i-1 alone; we apply the opposite force to node i as well so internal forces keep momentum.
// It has no energy (it is how the model turns twist into out-of-plane motion).
inline Vec3 twist_coupling(const Vec3& u, const Vec3& u_next, double twist, double k_t, double link_length) {
  const Vec3 n = u_next.cross(u);
  const double nn = n.norm();
  const double denom = u.norm() * u_next.norm();
  if (nn <= 1e-14 * denom) return Vec3::Zero();
  const double sin_angle = nn / denom;
  return (k_t * twist / link_length) * sin_angle * (n / nn);
}

// ---- Contact between two non-adjacent links, eq. (10): F = k_c exp(k_o d) o_ij ------------------
// d = contact distance (one diameter) - distance between the links' closest points, so d > 0 is a
// penetration. The potential is (k_c / k_o) exp(k_o d).
struct SegmentClosest {
  double s, t;   // parameters on segment (p0,p1) and (q0,q1)
  Vec3 p, q;     // closest points
  double distance;
};

inline SegmentClosest closest_points(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  // Clamped closest points of two segments (the classic two-step clamp; exact for non-parallel,
  // and a valid closest pair for parallel segments).
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  const double c = d1.dot(r), b = d1.dot(d2);
  const double denom = a * e - b * b;
  if (denom > 1e-12 * a * e) s = std::clamp((b * f - c * e) / denom, 0.0, 1.0);
  t = (b * s + f) / e;
  if (t < 0) {
    t = 0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1) {
    t = 1;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  SegmentClosest out;
  out.s = s;
  out.t = t;
  out.p = p0 + s * d1;
  out.q = q0 + t * d2;
  out.distance = (out.q - out.p).norm();
  return out;
}

struct ContactResult {
  double magnitude;   // N, along the normal (pushes q away from p)
  double stiffness;   // dF/d(penetration), N/m
  double energy;      // J
};

inline ContactResult contact(double distance, double contact_distance, double k_c, double k_o) {
  const double penetration = contact_distance - distance;
  const double f = k_c * std::exp(k_o * penetration);
  return {f, k_o * f, f / k_o};
}

// The contact force as the simulator applies it: (10) down to floor_distance (the hard gap that the
// projection keeps), constant below it. The exponential grows without bound into a penetration
// (10^12 N at zero distance for 3-0 nylon), and a pair left inside the gap by a projection that could
// not meet every constraint of a jammed knot would otherwise get a force that throws its nodes
// apart within one sub-step (issue 30). Energy continues linearly below the floor, so the force is
// still its exact gradient; stiffness there is the floor's, a majorant of the exact zero, which
// the implicit solve uses to keep the constant push stable.
inline ContactResult capped_contact(double distance, double contact_distance, double k_c, double k_o, double floor_distance) {
  if (distance >= floor_distance) return contact(distance, contact_distance, k_c, k_o);
  const ContactResult at_floor = contact(floor_distance, contact_distance, k_c, k_o);
  return {at_floor.magnitude, at_floor.stiffness, at_floor.energy + at_floor.magnitude * (floor_distance - distance)};
}

}  // namespace lapknot::physics::forces
