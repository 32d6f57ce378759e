#include "lapknot/physics/tissue.hpp"

#include <cmath>
#include <utility>

namespace lapknot::physics {

BoxDistance box_distance(const Vec3& centre, const Vec3& size, const Vec3& p) {
  const Vec3 half = 0.5 * size;
  const Vec3 local = p - centre;
  const Vec3 excess = local.cwiseAbs() - half;
  BoxDistance out;
  if ((excess.array() > 0).any()) {
    const Vec3 outside = excess.cwiseMax(0.0);
    out.distance = outside.norm();
    Vec3 direction = Vec3::Zero();
    for (int k = 0; k < 3; ++k) direction[k] = outside[k] * (local[k] >= 0 ? 1 : -1);
    out.normal = direction / out.distance;
    return out;
  }
  int axis = 0;
  excess.maxCoeff(&axis);  // the least negative: the nearest face
  out.distance = excess[axis];
  out.normal = Vec3::Zero();
  out.normal[axis] = local[axis] >= 0 ? 1 : -1;
  return out;
}

bool inside_box(const Vec3& centre, const Vec3& size, const Vec3& p) {
  return ((p - centre).cwiseAbs() - 0.5 * size).maxCoeff() < 0;
}

bool segment_crosses_box(const Vec3& centre, const Vec3& size, const Vec3& a, const Vec3& b, Vec3& point, Vec3& normal) {
  // Slab clipping of the segment; the crossing is where it enters (a outside) or leaves (a inside).
  const Vec3 lo = centre - 0.5 * size, hi = centre + 0.5 * size, d = b - a;
  const bool a_in = inside_box(centre, size, a);
  if (a_in == inside_box(centre, size, b)) return false;
  double t_enter = 0, t_leave = 1;
  int enter_axis = -1, leave_axis = -1;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-15) continue;
    double t0 = (lo[k] - a[k]) / d[k], t1 = (hi[k] - a[k]) / d[k];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_enter) { t_enter = t0; enter_axis = k; }
    if (t1 < t_leave) { t_leave = t1; leave_axis = k; }
  }
  const double t = a_in ? t_leave : t_enter;
  const int axis = a_in ? leave_axis : enter_axis;
  if (axis < 0) return false;
  point = a + t * d;
  normal = Vec3::Zero();
  normal[axis] = point[axis] > centre[axis] ? 1 : -1;
  return true;
}

}  // namespace lapknot::physics
