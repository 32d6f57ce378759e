// The environment: FCL broad phase over the scene's objects, exact narrow phase, contact loads for
// the thread's implicit solve, hard projection, grasping, the needle body and the stitch.
//
// Contact model (docs/environment.md). Every object is made of capsules (instrument shafts and jaws,
// the needle's arc as a chain of segments) or is the pad (a box, or a closed triangle mesh). The
// thread is tested link by link against capsules (jaws are thin: links must not slip between
// nodes) and node by node against the pad (it is large and flat). Each contact is
//   - a penalty layer one thread radius thick outside the object's surface plus the thread radius,
//     f = k (skin - gap) n, with its stiffness in the implicit solve (stable at haptic dt);
//   - a regularised Coulomb friction, the force mu N v_t / sqrt(|v_t|^2 + eps^2) written as a
//     damping c = mu N / sqrt(|v_t|^2 + eps^2) on the tangent plane (v_t from the step's start),
//     treated implicitly: it holds a thread still below mu N (creep speed < eps) and slides at mu N
//     above, which is what gives the capstan law around a shaft;
//   - a hard projection after the step that keeps the centre line at least one thread radius out,
//     on the side it was on at the START of the step: for a capsule the side is taken against the
//     object's previous pose, so a jaw sweeping past a link in one step pushes it along instead of
//     jumping through it (what the self-contact does with its tetrahedron sign).
// A stitch puncture is a ring: the thread's point passing the puncture (RingPoint) is pulled to it
// by a spring across the thread, with friction along the thread from that force plus a constant
// tissue drag, all soft and implicit (no hard projection); the reactions add to the pull on the pad.
#include "lapknot/physics/environment.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision_object.h>

#include "lapknot/physics/forces.hpp"

namespace lapknot::physics {

using Mat3 = Eigen::Matrix3d;

namespace {

constexpr int kChunkLinks = 8;          // thread links per broad-phase object
constexpr int kNeedleSegments = 8;      // capsules along the needle for thread contact
constexpr int kNeedleSkipLinks = 4;     // links next to the swage never touch the needle
constexpr int kHeldByNone = -1;

enum class Owner { Instrument, Needle };

struct Capsule {
  Vec3 a = Vec3::Zero(), b = Vec3::Zero();            // axis now
  Vec3 prev_a = Vec3::Zero(), prev_b = Vec3::Zero();  // axis at the start of the step
  double radius = 0;
  Owner owner = Owner::Instrument;
  int index = 0;                                      // instrument index
};

Capsule make_capsule(double radius, Owner owner, int index) {
  Capsule c;
  c.radius = radius;
  c.owner = owner;
  c.index = index;
  return c;
}

struct LinkContact {     // thread link vs capsule
  int link = 0, capsule = 0;
  Vec3 side = Vec3::Zero();  // unit, from the capsule axis to the link at the start of the step
};

struct NodeContact {     // thread node vs pad
  int node = 0;
};

// Where the thread passes a puncture: the point of link `link` at t whose plane across the thread
// (normal to the tangent interpolated between the two nodes' tangents) holds the puncture centre.
// Unlike the nearest point, it moves smoothly over a node as the thread slides (the nearest point
// sticks at a corner of the polyline, which made the sliding stick and slip).
struct RingPoint {
  double t = 0;
  Vec3 point = Vec3::Zero();
  Vec3 tangent = Vec3::UnitX();   // unit
  Vec3 offset = Vec3::Zero();     // point - centre, across the tangent
};

struct Ring {
  Puncture puncture;
  int link = -1;          // tracked link through the ring, -1 until the thread reaches it
  bool active = false;
  bool swage_went_in = false;  // the swage has been inside the pad since this puncture was made
};

// What the steps of Environment::collide share: the sub-step's inputs, and the reactions of the
// thread on the pad and on each instrument that they sum (kept from the first sub-step).
struct ContactPass {
  const ThreadState& s;
  std::span<const char> is_control;
  double h = 0;
  bool implicit = true;
  Vec3 pull = Vec3::Zero();
  std::array<Vec3, 2> on_instrument = {Vec3::Zero(), Vec3::Zero()};
  std::array<double, 2> on_instrument_stiffness = {0, 0};
};

// What the steps of Environment::project share: the thread it corrects, its positions at the
// step's start, which nodes are controlled, and the mass of a free needle that node 0 carries.
struct Projection {
  ThreadState& s;
  std::span<const Vec3> start;
  std::span<const char> is_control;
  double needle_mass = 0;
};

Mat3 outer(const Vec3& n) { return n * n.transpose(); }

// Closest point of triangle abc to p: the Voronoi regions of the vertices, then of the edges,
// else the face (barycentric).
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1 / (va + vb + vc);
  return a + (vb * denom) * ab + (vc * denom) * ac;
}

fcl::Transform3d transform_of(const Vec3& a, const Vec3& b) {
  fcl::Transform3d x = fcl::Transform3d::Identity();
  const Vec3 d = b - a;
  if (d.norm() > 0) x.linear() = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), d).toRotationMatrix();
  x.translation() = 0.5 * (a + b);
  return x;
}

}  // namespace

// Everything in the environment that a step changes, beside the thread's own state: instrument
// poses, grasps, the needle, the punctures and their rings, the pad's status, the capsules' poses
// at the step's start. What every sub-step rebuilds from these (contacts, loads, the broad phase,
// the stitch's exempt nodes) is not in it. Saving and restoring it is one assignment each
// (Environment::save and restore), so a failed or rejected sub-step, or a failed step, leaves the
// whole world as it was, and the simulator can retry it.
struct EnvironmentDynamics {
  std::vector<Instrument> instruments;
  std::vector<double> previous_opening;
  std::vector<TrocarPose> previous_pose;
  std::vector<Vec3> node_offset;                 // grasped node in the tip frame

  // Needle.
  NeedleState needle;
  int needle_holder = kHeldByNone;
  Eigen::Isometry3d needle_in_tip = Eigen::Isometry3d::Identity();
  Vec3 thread_on_needle = Vec3::Zero();   // force of the thread at the swage, last step (held)
  Vec3 swage_velocity_before = Vec3::Zero();  // node 0 at the step's start (free needle)
  Vec3 last_tip = Vec3::Zero(), last_swage = Vec3::Zero();
  int node0_control = -1;                  // index in grasp.controls

  // Pad.
  PadStatus pad;
  Vec3 pad_pull_accumulator = Vec3::Zero();
  std::array<Vec3, 2> instrument_contact = {Vec3::Zero(), Vec3::Zero()};  // first sub-step's reactions
  std::array<double, 2> instrument_contact_stiffness = {0, 0};             // and their stiffness

  std::vector<Capsule> capsules;           // axes now and at the step's start
  std::vector<Ring> rings;
  std::vector<Puncture> punctures;
  double step_dt = 1e-3;
  bool first_substep = true;
  EnvironmentCounters counters;
  GraspState grasp;
};

struct Environment::Impl : EnvironmentDynamics {
  EnvironmentDefinition def;
  ThreadModel thread_model;                // a copy: the environment does not depend on the caller's
  const ThreadModel* model = &thread_model;
  double thread_radius = 0;
  int n = 0;

  bool has_needle = false;
  NeedleShape needle_shape;

  bool has_pad = false, pad_is_mesh = false;
  TriangleMesh mesh;
  std::vector<Vec3> mesh_normals;

  // FCL (its objects are placed from the capsules in every sub-step).
  std::vector<std::shared_ptr<fcl::Capsuled>> capsule_shapes;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> objects;   // capsules, then the pad
  int pad_object = -1;
  std::vector<std::shared_ptr<fcl::Sphered>> chunk_shapes;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> chunks;
  fcl::DynamicAABBTreeCollisionManagerd object_manager, thread_manager;
  bool managers_ready = false;
  std::vector<std::pair<int, int>> candidates;                   // (chunk, object)

  // Rebuilt by every sub-step.
  std::vector<LinkContact> link_contacts;
  std::vector<NodeContact> node_contacts;
  std::vector<char> pad_exempt;           // nodes inside the stitch: no pad contact
  int inside_from = 0, inside_to = -1;    // nodes held inside the pad (between two rings)
  std::vector<NodeLoad> loads;
  std::vector<double> link_length;
  std::vector<Vec3> correction;
  std::vector<ControlNode> step_controls;  // step(): caller's plus the environment's (reused)

  // Checkpoints (Environment::save): copies reuse their buffers, so saving allocates only when a
  // vector has grown (a new puncture).
  std::array<EnvironmentDynamics, 3> saved;
  EnvironmentDynamics& dynamics() { return *this; }

  double skin() const { return thread_radius; }
  // Rest length along the thread from the held node to the nearer end of `link`.
  double grip_length(int held, int link) const {
    const int from = link >= held ? held : link + 1, to = link >= held ? link : held;
    double length = 0;
    for (int i = from; i < to; ++i) length += model->link_rest_length[i];
    return length;
  }

  void build_objects();
  void place_capsules(bool start_of_step);
  void refresh_fcl(const ThreadState& s);
  void find_candidates();
  BoxDistance pad_distance(const Vec3& p) const;
  Vec3 capsule_velocity(const Capsule& c, double t) const;
  void add_link_load(int link, double t, const Vec3& normal, double depth, const Vec3& object_velocity,
                     const ThreadState& s, std::span<const char> is_control, double h, bool implicit, Vec3* reaction);
  void update_needle(double dt);
  Vec3 link_side(const ThreadState& s, int link, const Capsule& c) const;
  std::vector<PointLoad> needle_contact_loads(const Eigen::Isometry3d& pose, const Vec3& swage_velocity,
                                          const Vec3& angular_velocity) const;
  Eigen::Isometry3d free_needle_pose(const Vec3& swage) const;
  void update_punctures(double time);
  void track_rings(const ThreadState& s);
  void measure_slit(const ThreadState& s);
  Vec3 node_tangent(const ThreadState& s, int i) const;
  bool ring_point(const ThreadState& s, int link, const Vec3& centre, RingPoint& out) const;

  // update()'s steps, in the order it runs them (then update_needle and update_punctures).
  void update_jaws(const ThreadState& s, std::size_t i);
  void grasp_needle(std::size_t i);
  void grasp_thread_node(const ThreadState& s, std::size_t i);
  void collect_controls(const ThreadState& s);
  // collide()'s steps, in the order it runs them.
  void start_contacts(const ThreadState& s);
  void candidate_loads(ContactPass& pass);
  void pad_node_loads(ContactPass& pass, int first, int last);
  bool skips_link_contact(const ThreadState& s, int link, int object) const;
  bool pinched_between_jaws(const ThreadState& s, int link, int object) const;
  void capsule_link_load(ContactPass& pass, int link, int object);
  void stitch_channel_loads(ContactPass& pass);
  void ring_loads(ContactPass& pass);
  void free_needle_loads(ContactPass& pass);
  void keep_first_substep_reactions(const ContactPass& pass);
  // project()'s steps.
  double inverse_mass(const Projection& p, int i) const;
  void push_link_point(Projection& p, int link, double t, const Vec3& dx_total);
  void lift_free_needle(Projection& p);
  void project_contacts(Projection& p);
  void project_capsule_contacts(Projection& p);
  void project_pad_contacts(Projection& p);
  void restore_link_lengths(Projection& p);
  void drop_approach_velocity(Projection& p);
};

void Environment::Impl::build_objects() {
  capsules.clear();
  for (std::size_t i = 0; i < instruments.size(); ++i) {
    const InstrumentGeometry& g = instruments[i].geometry();
    capsules.push_back(make_capsule(g.shaft_radius, Owner::Instrument, static_cast<int>(i)));
    capsules.push_back(make_capsule(g.jaw_radius, Owner::Instrument, static_cast<int>(i)));
    capsules.push_back(make_capsule(g.jaw_radius, Owner::Instrument, static_cast<int>(i)));
  }
  if (has_needle) {
    for (int k = 0; k < kNeedleSegments; ++k) capsules.push_back(make_capsule(0.5 * def.needle->wire_diameter, Owner::Needle, 0));
  }
  place_capsules(true);
  for (Capsule& c : capsules) {
    auto shape = std::make_shared<fcl::Capsuled>(c.radius, std::max((c.b - c.a).norm(), 1e-6));
    capsule_shapes.push_back(shape);
    objects.push_back(std::make_unique<fcl::CollisionObjectd>(shape, transform_of(c.a, c.b)));
  }
  if (has_pad) {
    std::shared_ptr<fcl::CollisionGeometryd> geometry;
    fcl::Transform3d x = fcl::Transform3d::Identity();
    if (pad_is_mesh) {
      // Broad phase: the mesh's bounding box (inflated by the contact reach). The narrow phase is
      // the exact closest triangle (pad meshes are small). FCL's own BVHModel is not used: in FCL
      // 0.7 it frees with free() what it allocated with new[] (AddressSanitizer stops on it).
      const Vec3 lo = mesh.lower(), hi = mesh.upper();
      geometry = std::make_shared<fcl::Boxd>(hi - lo + Vec3::Constant(4 * thread_radius));
      x.translation() = 0.5 * (lo + hi);
      for (const auto& t : mesh.triangles) {
        const Vec3 e1 = mesh.vertices[t[1]] - mesh.vertices[t[0]], e2 = mesh.vertices[t[2]] - mesh.vertices[t[0]];
        mesh_normals.push_back(e1.cross(e2).normalized());
      }
    } else {
      // The box inflated by the contact reach, so that the broad phase sees nodes in the skin.
      geometry = std::make_shared<fcl::Boxd>(def.pad->size + Vec3::Constant(4 * thread_radius));
      x.translation() = def.pad->centre;
    }
    pad_object = static_cast<int>(objects.size());
    objects.push_back(std::make_unique<fcl::CollisionObjectd>(geometry, x));
  }
  for (std::size_t k = 0; k < objects.size(); ++k) {
    objects[k]->setUserData(reinterpret_cast<void*>(static_cast<std::intptr_t>(k)));
    objects[k]->computeAABB();
    object_manager.registerObject(objects[k].get());
  }
  const int links = n - 1;
  const int chunk_count = (links + kChunkLinks - 1) / kChunkLinks;
  for (int c = 0; c < chunk_count; ++c) {
    auto shape = std::make_shared<fcl::Sphered>(1e-3);
    chunk_shapes.push_back(shape);
    chunks.push_back(std::make_unique<fcl::CollisionObjectd>(shape, fcl::Transform3d::Identity()));
    chunks.back()->setUserData(reinterpret_cast<void*>(static_cast<std::intptr_t>(-(c + 1))));
    thread_manager.registerObject(chunks.back().get());
  }
}

void Environment::Impl::place_capsules(bool start_of_step) {
  std::size_t k = 0;
  for (const Instrument& instrument : instruments) {
    const Segment parts[3] = {instrument.shaft(), instrument.jaw(0), instrument.jaw(1)};
    for (const Segment& part : parts) {
      capsules[k].a = part.a;
      capsules[k].b = part.b;
      ++k;
    }
  }
  if (has_needle) {
    const Eigen::Isometry3d pose = needle.pose();
    const int samples = static_cast<int>(needle_shape.samples.size());
    for (int s = 0; s < kNeedleSegments; ++s) {
      const int i0 = s * (samples - 1) / kNeedleSegments, i1 = (s + 1) * (samples - 1) / kNeedleSegments;
      capsules[k].a = pose * needle_shape.samples[i0];
      capsules[k].b = pose * needle_shape.samples[i1];
      ++k;
    }
  }
  if (start_of_step) {
    for (Capsule& c : capsules) {
      c.prev_a = c.a;
      c.prev_b = c.b;
    }
  }
}

void Environment::Impl::refresh_fcl(const ThreadState& s) {
  // FCL order: transforms, then each object's AABB, then the managers' update().
  const double reach = thread_radius + skin();
  for (std::size_t k = 0; k < capsules.size(); ++k) {
    const Capsule& c = capsules[k];
    const double sweep = std::max((c.a - c.prev_a).norm(), (c.b - c.prev_b).norm());
    capsule_shapes[k]->radius = c.radius + reach + sweep;
    capsule_shapes[k]->lz = std::max((c.b - c.a).norm(), 1e-6);
    capsule_shapes[k]->computeLocalAABB();
    objects[k]->setTransform(transform_of(c.a, c.b));
    objects[k]->computeAABB();
  }
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    const int first = static_cast<int>(c) * kChunkLinks, last = std::min(n - 1, first + kChunkLinks);
    Vec3 lo = s.position[first], hi = s.position[first];
    for (int i = first; i <= last; ++i) {
      lo = lo.cwiseMin(s.position[i]);
      hi = hi.cwiseMax(s.position[i]);
    }
    chunk_shapes[c]->radius = 0.5 * (hi - lo).norm() + 2 * thread_radius;
    chunk_shapes[c]->computeLocalAABB();
    fcl::Transform3d x = fcl::Transform3d::Identity();
    x.translation() = 0.5 * (lo + hi);
    chunks[c]->setTransform(x);
    chunks[c]->computeAABB();
  }
  if (!managers_ready) {
    object_manager.setup();
    thread_manager.setup();
    managers_ready = true;
  } else {
    object_manager.update();
    thread_manager.update();
  }
}

void Environment::Impl::find_candidates() {
  candidates.clear();
  auto callback = [](fcl::CollisionObjectd* o1, fcl::CollisionObjectd* o2, void* data) {
    auto* out = static_cast<std::vector<std::pair<int, int>>*>(data);
    auto id1 = static_cast<int>(reinterpret_cast<std::intptr_t>(o1->getUserData()));
    auto id2 = static_cast<int>(reinterpret_cast<std::intptr_t>(o2->getUserData()));
    if (id1 < 0 && id2 >= 0) out->emplace_back(-id1 - 1, id2);
    if (id2 < 0 && id1 >= 0) out->emplace_back(-id2 - 1, id1);
    return false;  // keep going
  };
  object_manager.collide(&thread_manager, &candidates, callback);
  counters.broadphase_pairs = static_cast<long>(candidates.size());
}

BoxDistance Environment::Impl::pad_distance(const Vec3& p) const {
  if (!pad_is_mesh) return box_distance(def.pad->centre, def.pad->size, p);
  // Nearest triangle; the side from its outward normal (closed mesh). Where several triangles are
  // equally near (an edge or a corner), the one facing p most squarely decides the side.
  BoxDistance out;
  double best = std::numeric_limits<double>::infinity(), facing = -1;
  for (std::size_t k = 0; k < mesh.triangles.size(); ++k) {
    const auto& t = mesh.triangles[k];
    const Vec3 q = closest_on_triangle(p, mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]);
    const double d = (p - q).norm();
    const double f = d > 1e-15 ? std::abs(mesh_normals[k].dot(p - q)) / d : 1.0;
    if (d < best - 1e-12 || (d < best + 1e-12 && f > facing)) {
      const bool inside = mesh_normals[k].dot(p - q) < 0;
      best = std::min(best, d);
      facing = f;
      out.distance = inside ? -d : d;
      out.normal = d > 1e-12 ? Vec3((inside ? -1.0 : 1.0) * (p - q) / d) : mesh_normals[k];
    }
  }
  return out;
}

Vec3 Environment::Impl::capsule_velocity(const Capsule& c, double t) const {
  return ((1 - t) * (c.a - c.prev_a) + t * (c.b - c.prev_b)) / step_dt;
}

void Environment::Impl::add_link_load(int link, double t, const Vec3& normal, double depth, const Vec3& object_velocity,
                                      const ThreadState& s, std::span<const char> is_control, double h, bool implicit,
                                      Vec3* reaction) {
  // depth = skin - gap > 0. Normal force, friction damping on the tangent plane, split (1-t, t).
  const double k = def.contact_stiffness;
  const double normal_force = k * depth;
  const Vec3 v = (1 - t) * s.velocity[link] + t * s.velocity[link + 1] - object_velocity;
  const Vec3 v_t = v - v.dot(normal) * normal;
  double c = def.friction * normal_force / std::sqrt(v_t.squaredNorm() + def.friction_smoothing * def.friction_smoothing);
  const Mat3 tangent = Mat3::Identity() - outer(normal);
  const double w[2] = {1 - t, t};
  Vec3 total = Vec3::Zero();
  for (int e = 0; e < 2; ++e) {
    const int node = link + e;
    if (w[e] <= 0 || is_control[node]) continue;
    double ce = c * w[e];
    // The explicit scheme cannot take a damping past m / h: cap it there (it then under-holds).
    if (!implicit) ce = std::min(ce, 0.5 * model->node_mass[node] / h);
    NodeLoad load;
    load.node = node;
    load.force = w[e] * normal_force * normal - ce * (tangent * (s.velocity[node] - object_velocity));
    load.stiffness = (w[e] * k) * outer(normal);
    load.damping = ce * tangent;
    total += load.force;
    loads.push_back(load);
  }
  if (reaction) *reaction -= total;
}

Vec3 Environment::Impl::link_side(const ThreadState& s, int link, const Capsule& c) const {
  // The side a link is kept on: against the capsule's pose at the step's start on the first
  // sub-step, later against its current pose (the previous sub-steps already kept the thread on
  // its side of it). A link that was inside the capsule at the start (a released grasp) has no
  // side: it goes out the nearest way. Unit, from the capsule's axis towards the link.
  const Vec3& p0 = s.position[link];
  const Vec3& p1 = s.position[link + 1];
  const auto now = forces::closest_points(p0, p1, c.a, c.b);
  const auto before = first_substep ? forces::closest_points(p0, p1, c.prev_a, c.prev_b) : now;
  Vec3 side = before.distance > c.radius ? before.p - before.q : now.p - now.q;
  if (side.norm() < 1e-12) side = Vec3(c.b - c.a).unitOrthogonal();
  return side.normalized();
}

void Environment::Impl::update_needle(double dt) {
  if (!has_needle) return;
  last_tip = needle.pose() * needle_shape.tip();
  if (needle_holder == kHeldByNone) return;  // a free needle moves with node 0: finish_step()
  const Eigen::Isometry3d pose = instruments[needle_holder].tip_frame() * needle_in_tip;
  const Eigen::Isometry3d before = needle.pose();
  needle.velocity = (pose.translation() - before.translation()) / dt;
  const Eigen::AngleAxisd turn(pose.linear() * before.linear().transpose());
  needle.angular_velocity = turn.axis() * (turn.angle() / dt);
  needle.position = pose.translation();
  needle.orientation = Eigen::Quaterniond(pose.linear()).normalized();
}

std::vector<PointLoad> Environment::Impl::needle_contact_loads(const Eigen::Isometry3d& pose, const Vec3& swage_velocity,
                                                               const Vec3& angular_velocity) const {
  // Penalty and regularised friction at each sample of the arc within a wire radius of the pad or
  // of an instrument's shaft or jaws (a free needle rests on them, and is pushed by them).
  std::vector<PointLoad> out;
  const double k = def.needle->contact_stiffness, mu = def.needle->friction;
  const double radius = 0.5 * def.needle->wire_diameter;
  const Vec3 swage = pose * needle_shape.swage();
  auto add = [&](const Vec3& p, const Vec3& normal, double depth, const Vec3& object_velocity) {
    const Vec3 v = swage_velocity + angular_velocity.cross(p - swage) - object_velocity;
    const Vec3 v_t = v - v.dot(normal) * normal;
    const double c = mu * k * depth / std::sqrt(v_t.squaredNorm() + def.friction_smoothing * def.friction_smoothing);
    PointLoad contact;
    contact.point = p;
    contact.stiffness = k * outer(normal);
    contact.damping = c * (Mat3::Identity() - outer(normal));
    // The friction is the damping term, against the velocity relative to the object.
    contact.force = k * depth * normal + contact.damping * object_velocity;
    out.push_back(contact);
  };
  for (const Vec3& sample : needle_shape.samples) {
    const Vec3 p = pose * sample;
    if (has_pad) {
      const BoxDistance d = pad_distance(p);
      if (radius - d.distance > 0) add(p, d.normal, radius - d.distance, Vec3::Zero());
    }
    for (const Capsule& c : capsules) {
      if (c.owner != Owner::Instrument) continue;
      const Vec3 axis = c.b - c.a;
      const double t = axis.squaredNorm() > 0 ? std::clamp((p - c.a).dot(axis) / axis.squaredNorm(), 0.0, 1.0) : 0.0;
      const Vec3 out_of_axis = p - (c.a + t * axis);
      const double distance = out_of_axis.norm();
      const double depth = c.radius + radius - distance;
      if (depth <= 0 || distance <= 1e-12) continue;
      add(p, out_of_axis / distance, depth, capsule_velocity(c, t));
    }
  }
  return out;
}

Eigen::Isometry3d Environment::Impl::free_needle_pose(const Vec3& swage) const {
  Eigen::Isometry3d pose = needle.pose();
  pose.translation() += swage - pose * needle_shape.swage();
  return pose;
}

void Environment::Impl::update_punctures(double time) {
  if (!has_needle || !has_pad || pad_is_mesh) return;
  const Eigen::Isometry3d pose = needle.pose();
  const Vec3 tip_now = pose * needle_shape.tip();
  Vec3 point, normal;
  if (segment_crosses_box(def.pad->centre, def.pad->size, last_tip, tip_now, point, normal)) {
    Ring ring;
    ring.puncture.position = point;
    ring.puncture.normal = normal;
    ring.puncture.entry = !inside_box(def.pad->centre, def.pad->size, last_tip);
    ring.puncture.time = time;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t m = 0; m < def.pad->marks.size(); ++m) {
      const double d = (def.pad->marks[m] - point).norm();
      if (d < best) {
        best = d;
        ring.puncture.nearest_mark = static_cast<int>(m);
        ring.puncture.mark_distance_mm = 1e3 * d;
      }
    }
    punctures.push_back(ring.puncture);
    rings.push_back(ring);
  }
  // A ring takes the thread once the swage has followed the tip through the pad's surface there:
  // into the pad for an entry; for an exit, out of it after having been in (when the tip comes out,
  // the swage of a needle still being driven is usually outside on the entry side: not through yet).
  const Vec3 swage_now = pose * needle_shape.swage();
  const bool swage_in = inside_box(def.pad->centre, def.pad->size, swage_now);
  for (Ring& ring : rings) {
    if (ring.active) continue;
    ring.swage_went_in = ring.swage_went_in || swage_in;
    const bool through = ring.puncture.entry ? swage_in : ring.swage_went_in && !swage_in;
    if (through && (swage_now - ring.puncture.position).norm() < def.needle->chord) {
      ring.active = true;
      ring.link = 0;
    }
  }
  last_swage = swage_now;
  for (std::size_t k = 0; k < rings.size(); ++k) punctures[k].holds_thread = rings[k].active;
}

Vec3 Environment::Impl::node_tangent(const ThreadState& s, int i) const {
  const Vec3 d = s.position[std::min(i + 1, n - 1)] - s.position[std::max(i - 1, 0)];
  const double l = d.norm();
  return l > 0 ? Vec3(d / l) : Vec3::UnitX();
}

bool Environment::Impl::ring_point(const ThreadState& s, int link, const Vec3& centre, RingPoint& out) const {
  // (x(t) - centre) . u(t) = 0 with x and u linear in t: a quadratic a + b t + c t^2.
  const Vec3 x0 = s.position[link], d = s.position[link + 1] - x0;
  const Vec3 u0 = node_tangent(s, link), du = node_tangent(s, link + 1) - u0;
  const Vec3 r = x0 - centre;
  const double a = r.dot(u0), b = d.dot(u0) + r.dot(du), c = d.dot(du);
  const double g1 = a + b + c;
  if (a * g1 > 0) return false;  // the plane does not sweep the centre along this link
  double t;
  if (std::abs(c) < 1e-12 * (std::abs(b) + 1e-300)) {
    t = std::abs(b) > 0 ? -a / b : 0.5;
  } else {
    const double disc = std::sqrt(std::max(0.0, b * b - 4 * a * c));
    const double q = -0.5 * (b + std::copysign(disc, b));  // the stable pair of roots
    const double t1 = q / c, t2 = std::abs(q) > 0 ? a / q : -1;
    t = (t1 >= 0 && t1 <= 1) ? t1 : t2;
  }
  out.t = std::clamp(t, 0.0, 1.0);
  out.point = x0 + out.t * d;
  const Vec3 u = u0 + out.t * du;
  out.tangent = u.norm() > 0 ? Vec3(u.normalized()) : Vec3(d.normalized());
  out.offset = out.point - centre;
  out.offset -= out.offset.dot(out.tangent) * out.tangent;
  return true;
}

void Environment::Impl::track_rings(const ThreadState& s) {
  // Each ring follows the link where the thread passes its centre (RingPoint), the nearest such
  // within two links of the last one (the thread slides a fraction of a link per sub-step), so a
  // part of the thread that merely passes near the puncture (a tail on the pad) never captures it.
  for (Ring& ring : rings) {
    if (!ring.active) continue;
    int lo = 0, hi = n - 2;
    if (ring.link >= 0) {
      lo = std::max(0, ring.link - 2);
      hi = std::min(n - 2, ring.link + 2);
    }
    double best = std::numeric_limits<double>::infinity();
    int found = -1;
    RingPoint rp;
    bool cut = false;  // a parted link in the window: the end of a piece is at the ring
    for (int i = lo; i <= hi; ++i) {
      if (!s.intact(i)) {
        cut = true;
        continue;
      }
      if (ring_point(s, i, ring.puncture.position, rp) && rp.offset.norm() < best) {
        best = rp.offset.norm();
        found = i;
      }
    }
    if (found >= 0) {
      ring.link = found;
      continue;
    }
    // No link passes the centre: the thread's end is at the ring. A free end slips out of the
    // tissue; node 0 carries the needle when there is one and never slips.
    const bool low_end = lo == 0 && !has_needle, high_end = hi == n - 2;
    if (low_end || high_end || cut) {
      ring.active = false;
      ring.link = -1;
    }
  }
  for (std::size_t k = 0; k < rings.size(); ++k) punctures[k].holds_thread = rings[k].active;
  // The thread in the tissue: the nodes of each ring's link, and from there every node inside the
  // pad connected to it along the thread, have no pad contact (they are in the stitch channel).
  std::fill(pad_exempt.begin(), pad_exempt.end(), 0);
  int lo = -1, hi = -1, active = 0;
  auto in_pad = [&](int i) { return has_pad && pad_distance(s.position[i]).distance < thread_radius; };
  for (const Ring& ring : rings) {
    if (!ring.active || ring.link < 0) continue;
    ++active;
    lo = lo < 0 ? ring.link : std::min(lo, ring.link);
    hi = std::max(hi, ring.link);
    pad_exempt[ring.link] = pad_exempt[ring.link + 1] = 1;
    for (int i = ring.link - 1; i >= 0 && in_pad(i); --i) pad_exempt[i] = 1;
    for (int i = ring.link + 2; i < n && in_pad(i); ++i) pad_exempt[i] = 1;
  }
  // A complete stitch: the thread between the rings stays inside the pad (the tissue bridge holds
  // it when the tails are pulled); the nodes next to the rings are the rings' business.
  inside_from = active >= 2 && has_pad && !pad_is_mesh ? lo + 2 : 0;
  inside_to = active >= 2 && has_pad && !pad_is_mesh ? hi - 1 : -1;
}

void Environment::Impl::measure_slit(const ThreadState& s) {
  pad.slit_gap = -1;
  pad.slit_tension = 0;
  const PadDefinition& p = *def.pad;
  const Vec3 along = p.slit_end - p.slit_start;
  if (along.norm() <= 0) return;
  // The first two active punctures on opposite sides of the slit's line (seen along their normal).
  const Ring* a = nullptr;
  const Ring* b = nullptr;
  auto side = [&](const Ring& r) { return along.cross(r.puncture.position - p.slit_start).dot(r.puncture.normal); };
  for (const Ring& r : rings) {
    if (!r.active || r.link < 0) continue;
    if (!a) {
      a = &r;
    } else if (side(*a) * side(r) < 0) {
      b = &r;
      break;
    }
  }
  if (!b) return;
  // The thread in the tissue: the links between the two punctures' links (or those links if they
  // are neighbours); its tension is their mean stretch force.
  const int lo = std::min(a->link, b->link), hi = std::max(a->link, b->link);
  const int first = hi - lo >= 2 ? lo + 1 : lo, last = hi - lo >= 2 ? hi - 1 : hi;
  double tension = 0;
  for (int i = first; i <= last; ++i) {
    tension += model->stretch_stiffness[i] * ((s.position[i + 1] - s.position[i]).norm() - model->link_rest_length[i]);
  }
  tension = std::max(0.0, tension / (last - first + 1));
  const Vec3 stitch = b->puncture.position - a->puncture.position;
  const Vec3 across = a->puncture.normal.cross(along).normalized();
  const double cosine = stitch.norm() > 0 ? std::abs(stitch.normalized().dot(across)) : 0.0;
  pad.slit_tension = tension * cosine;
  pad.slit_gap = p.slit_opening * std::max(0.0, 1 - pad.slit_tension / p.slit_closing_force);
}

Environment::Environment(EnvironmentDefinition definition, const ThreadModel& thread) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.def = std::move(definition);
  m.thread_model = thread;
  m.model = &m.thread_model;
  m.n = thread.node_count;
  m.thread_radius = 0.5 * thread.diameter;
  if (m.def.instruments.size() > 2) throw std::invalid_argument("at most two instruments");
  if (!(m.def.friction >= 0) || !(m.def.friction_smoothing > 0) || !(m.def.contact_stiffness > 0)) {
    throw std::invalid_argument("friction >= 0, friction_smoothing > 0 and contact_stiffness > 0 are required");
  }
  for (const InstrumentDefinition& d : m.def.instruments) {
    m.instruments.emplace_back(d.geometry, d.pose);
    m.previous_opening.push_back(d.pose.jaw_opening);
    m.previous_pose.push_back(d.pose);
  }
  m.node_offset.assign(m.instruments.size(), Vec3::Zero());
  if (m.def.needle) {
    m.has_needle = true;
    m.needle_shape = make_needle_shape(*m.def.needle);
    m.needle.position = m.def.needle_start.position;
    m.needle.orientation = m.def.needle_start.orientation.normalized();
    m.needle_holder = m.def.needle_start.held_by;
    if (m.needle_holder >= static_cast<int>(m.instruments.size())) throw std::invalid_argument("needle held_by names no instrument");
    if (m.needle_holder != kHeldByNone) m.needle_in_tip = m.instruments[m.needle_holder].tip_frame().inverse() * m.needle.pose();
    m.last_tip = m.needle.pose() * m.needle_shape.tip();
    m.last_swage = m.needle.pose() * m.needle_shape.swage();
  }
  if (m.def.pad) {
    m.has_pad = true;
    if (!m.def.pad->mesh_file.empty()) {
      m.pad_is_mesh = true;
      m.mesh = load_mesh(m.def.pad->mesh_file, m.def.pad->mesh_scale);
    } else if (!(m.def.pad->size.minCoeff() > 0)) {
      throw std::invalid_argument("pad size must be positive");
    }
  }
  for (const PunctureDefinition& p : m.def.stitch) {
    Ring ring;
    ring.puncture.position = p.position;
    ring.puncture.normal = p.normal.normalized();
    ring.puncture.entry = p.entry;
    ring.active = true;
    if (m.has_pad) {
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < m.def.pad->marks.size(); ++k) {
        const double d = (m.def.pad->marks[k] - p.position).norm();
        if (d < best) {
          best = d;
          ring.puncture.nearest_mark = static_cast<int>(k);
          ring.puncture.mark_distance_mm = 1e3 * d;
        }
      }
    }
    ring.puncture.holds_thread = true;
    m.punctures.push_back(ring.puncture);
    m.rings.push_back(ring);
  }
  m.pad_exempt.assign(static_cast<std::size_t>(m.n), 0);
  m.link_length.assign(static_cast<std::size_t>(std::max(0, m.n - 1)), 0.0);
  m.correction.assign(static_cast<std::size_t>(m.n), Vec3::Zero());
  m.build_objects();
  for (std::size_t i = 0; i < m.instruments.size() && i < 2; ++i) m.grasp.instruments[i] = {};
  // A needle the scene starts in an instrument is held like one grasped (feedback, events, release).
  if (m.needle_holder != kHeldByNone) m.grasp.instruments[m.needle_holder].holds_needle = true;
}

Environment::~Environment() = default;

const EnvironmentDefinition& Environment::definition() const { return impl_->def; }
int Environment::instrument_count() const { return static_cast<int>(impl_->instruments.size()); }
const Instrument& Environment::instrument(int index) const { return impl_->instruments.at(index); }

void Environment::set_instrument_pose(int index, const TrocarPose& pose) { impl_->instruments.at(index).set_pose(pose); }

void Environment::set_instrument_tip_pose(int index, const Vec3& tip, const Eigen::Matrix3d& rotation, double jaw_opening) {
  impl_->instruments.at(index).set_tip_pose(tip, rotation, jaw_opening);
}

const GraspState& Environment::update(const ThreadState& s, double dt) {
  Impl& m = *impl_;
  m.step_dt = dt;
  m.first_substep = true;
  m.grasp.controls.clear();
  m.node0_control = -1;
  for (std::size_t i = 0; i < m.instruments.size(); ++i) m.update_jaws(s, i);
  m.update_needle(dt);
  m.update_punctures(s.time + dt);
  m.collect_controls(s);
  return m.grasp;
}

void Environment::Impl::update_jaws(const ThreadState& s, std::size_t i) {
  const Instrument& instrument = instruments[i];
  InstrumentFeedback& fb = grasp.instruments[i];
  const InstrumentGeometry& geo = instrument.geometry();
  const double opening = instrument.pose().jaw_opening;
  if (opening > geo.release_above) {
    if (fb.holds_needle) needle_holder = kHeldByNone;
    fb.grasped_node = -1;
    fb.holds_needle = false;
  }
  // Only closing jaws take hold: closed jaws bumping into a thread or the needle push it away.
  // The needle first, then (if the jaws did not take it) a thread node.
  const bool closing = opening < previous_opening[i];
  if (closing && fb.grasped_node < 0 && !fb.holds_needle && opening < geo.release_above) grasp_needle(i);
  if (closing && fb.grasped_node < 0 && !fb.holds_needle && opening < geo.release_above) grasp_thread_node(s, i);
  previous_opening[i] = opening;
}

void Environment::Impl::grasp_needle(std::size_t i) {
  // Grasped when some part of the needle touches both inner jaw faces, also out of the other
  // instrument (a hand-off: the needle goes to the jaws that closed on it last).
  if (!has_needle || needle_holder == static_cast<int>(i)) return;
  const Instrument& instrument = instruments[i];
  InstrumentFeedback& fb = grasp.instruments[i];
  const Eigen::Isometry3d pose = needle.pose();
  const double wire = def.needle->wire_diameter;
  for (const Vec3& sample : needle_shape.samples) {
    const Vec3 p = pose * sample;
    if (instrument.between_jaws(p) && instrument.inner_gap_at(p) <= wire) {
      if (needle_holder != kHeldByNone) grasp.instruments[needle_holder].holds_needle = false;
      fb.holds_needle = true;
      needle_holder = static_cast<int>(i);
      needle_in_tip = instrument.tip_frame().inverse() * pose;
      break;
    }
  }
}

void Environment::Impl::grasp_thread_node(const ThreadState& s, std::size_t i) {
  // A thread node between the jaws once both inner faces reach it (the penalty skin included),
  // or anything between them when the jaws close past grasp_below; the one nearest the jaws'
  // middle, not held by the other instrument.
  const Instrument& instrument = instruments[i];
  InstrumentFeedback& fb = grasp.instruments[i];
  const InstrumentGeometry& geo = instrument.geometry();
  const double opening = instrument.pose().jaw_opening;
  const double touch = model->diameter + 2 * skin();
  const Vec3 middle = instrument.tip() + 0.5 * geo.jaw_length * instrument.direction();
  double best = std::numeric_limits<double>::infinity();
  for (int node = has_needle ? 1 : 0; node < n; ++node) {
    bool taken = false;
    for (std::size_t j = 0; j < instruments.size(); ++j) taken = taken || (j != i && grasp.instruments[j].grasped_node == node);
    if (taken || !instrument.between_jaws(s.position[node])) continue;
    const bool crossed = opening < geo.grasp_below && previous_opening[i] >= geo.grasp_below;
    if (!crossed && instrument.inner_gap_at(s.position[node]) > touch) continue;
    const double d = (s.position[node] - middle).norm();
    if (d < best) {
      best = d;
      fb.grasped_node = node;
    }
  }
  if (fb.grasped_node >= 0) node_offset[i] = instrument.tip_frame().inverse() * s.position[fb.grasped_node];
}

void Environment::Impl::collect_controls(const ThreadState& s) {
  // Each grasped node follows its jaws; node 0 follows a held needle's swage.
  for (std::size_t i = 0; i < instruments.size(); ++i) {
    const InstrumentFeedback& fb = grasp.instruments[i];
    if (fb.grasped_node < 0) continue;
    ControlNode c;
    c.node = fb.grasped_node;
    c.position = instruments[i].tip_frame() * node_offset[i];
    grasp.controls.push_back(c);
  }
  if (has_needle) swage_velocity_before = s.velocity[0];
  if (has_needle && needle_holder != kHeldByNone) {
    ControlNode c;
    c.node = 0;
    c.position = needle.pose() * needle_shape.swage();
    node0_control = static_cast<int>(grasp.controls.size());
    grasp.controls.push_back(c);
  }
}

void Environment::finish_step(const ThreadState& s, std::span<const Vec3> forces, double dt) {
  Impl& m = *impl_;
  GraspState& g = m.grasp;
  std::size_t k = 0;
  for (std::size_t i = 0; i < m.instruments.size(); ++i) {
    InstrumentFeedback& fb = g.instruments[i];
    fb.force.setZero();
    fb.torque.setZero();
    if (fb.grasped_node >= 0 && k < forces.size()) {
      fb.force = forces[k];
      fb.torque = (s.position[fb.grasped_node] - m.instruments[i].tip()).cross(forces[k]);
      ++k;
    }
  }
  if (m.has_needle && m.node0_control >= 0 && m.node0_control < static_cast<int>(forces.size())) {
    m.thread_on_needle = forces[m.node0_control];
    if (m.needle_holder != kHeldByNone) {
      InstrumentFeedback& fb = g.instruments[m.needle_holder];
      const Vec3 tip = m.instruments[m.needle_holder].tip();
      const Vec3 weight = m.def.needle->mass * m.model->gravity;
      fb.force = m.thread_on_needle + weight;
      fb.torque = (m.needle.pose() * m.needle_shape.swage() - tip).cross(m.thread_on_needle) +
                  (m.needle.position - tip).cross(weight);
    }
  }
  if (m.has_needle && m.needle_holder == kHeldByNone) {
    // Turn the free needle about its swage (node 0) in the swage's accelerating frame.
    const Vec3 swage_acceleration = (s.velocity[0] - m.swage_velocity_before) / dt;
    const Eigen::Isometry3d pose = m.free_needle_pose(s.position[0]);
    m.needle.position = pose.translation();
    const auto contacts = m.needle_contact_loads(pose, s.velocity[0], m.needle.angular_velocity);
    rotate_needle(m.needle, m.needle_shape, m.def.needle->mass, m.def.needle->damping_rate,
                  m.model->gravity - swage_acceleration, contacts, dt);
    m.needle.velocity = s.velocity[0] + m.needle.angular_velocity.cross(m.needle.position - s.position[0]);
  }
  if (m.has_pad) {
    m.pad.pull = m.pad_pull_accumulator;
    const double alpha = std::min(1.0, dt / 0.02);
    m.pad.pull_filtered += alpha * (m.pad.pull.norm() - m.pad.pull_filtered);
    if (!m.pad.avulsed && m.pad.pull_filtered > m.def.pad->avulsion_force) {
      m.pad.avulsed = true;
      m.pad.avulsed_at = s.time;
    }
    m.measure_slit(s);
  }
  m.pad_pull_accumulator.setZero();
  for (std::size_t i = 0; i < m.instruments.size(); ++i) {
    g.instruments[i].contact_force = m.instrument_contact[i];
    g.instruments[i].contact_stiffness = m.instrument_contact_stiffness[i];
    m.instrument_contact[i].setZero();
    m.instrument_contact_stiffness[i] = 0;
  }
  for (std::size_t i = 0; i < m.instruments.size(); ++i) m.previous_pose[i] = m.instruments[i].pose();
  m.place_capsules(true);  // the next step's start poses
}

void Environment::save(Checkpoint which) { impl_->saved[static_cast<int>(which)] = impl_->dynamics(); }

void Environment::restore(Checkpoint which) { impl_->dynamics() = impl_->saved[static_cast<int>(which)]; }

StepReport Environment::step(Simulator& simulator, ThreadState& s, std::span<const ControlNode> caller, double dt) {
  save(Checkpoint::Tick);
  const GraspState& g = update(s, dt);
  std::vector<ControlNode>& all = impl_->step_controls;
  all.assign(caller.begin(), caller.end());
  all.insert(all.end(), g.controls.begin(), g.controls.end());
  simulator.set_environment(this);
  const StepReport report = simulator.step(s, all, dt);
  if (report.status != StepStatus::Ok) {
    restore(Checkpoint::Tick);
    return report;
  }
  const auto forces = simulator.control_forces();
  finish_step(s, forces.size() >= caller.size() ? forces.subspan(caller.size()) : std::span<const Vec3>{}, dt);
  return report;
}

void Environment::collide(const ThreadState& s, std::span<const char> is_control, double h, bool implicit) {
  Impl& m = *impl_;
  m.start_contacts(s);
  ContactPass pass{s, is_control, h, implicit};
  m.candidate_loads(pass);
  m.stitch_channel_loads(pass);
  m.ring_loads(pass);
  m.free_needle_loads(pass);
  m.keep_first_substep_reactions(pass);
  m.counters.contacts = static_cast<long>(m.loads.size());
}

void Environment::Impl::start_contacts(const ThreadState& s) {
  loads.clear();
  link_contacts.clear();
  node_contacts.clear();
  // Objects are at their end-of-step pose; the side normals use the pose at the step's start
  // (first sub-step) or at the previous sub-step's end (later sub-steps).
  place_capsules(false);
  refresh_fcl(s);
  find_candidates();
  track_rings(s);
}

void Environment::Impl::candidate_loads(ContactPass& pass) {
  for (const auto& [chunk, object] : candidates) {
    const int first = chunk * kChunkLinks, last = std::min(n - 2, first + kChunkLinks - 1);
    if (object == pad_object) {
      pad_node_loads(pass, first, last);
      continue;
    }
    for (int link = first; link <= last; ++link) {
      if (!skips_link_contact(pass.s, link, object)) capsule_link_load(pass, link, object);
    }
  }
}

void Environment::Impl::pad_node_loads(ContactPass& pass, int first, int last) {
  const ThreadState& s = pass.s;
  const double r = thread_radius;
  for (int node = first; node <= std::min(n - 1, last + 1); ++node) {
    if (node == last + 1 && last + 1 != n - 1) continue;  // the next chunk owns it
    if (pad_exempt[node]) continue;
    node_contacts.push_back({node});
    if (pass.is_control[node]) continue;
    const BoxDistance d = pad_distance(s.position[node]);
    const double depth = skin() - (d.distance - r);
    if (depth <= 0) continue;
    // A node is a link end: t = 0 on link `node` (or t = 1 on the last link).
    const int link = node < n - 1 ? node : node - 1;
    add_link_load(link, node < n - 1 ? 0.0 : 1.0, d.normal, depth, Vec3::Zero(), s, pass.is_control, pass.h, pass.implicit,
                  &pass.pull);
  }
}

bool Environment::Impl::skips_link_contact(const ThreadState& s, int link, int object) const {
  const Capsule& c = capsules[object];
  if (c.owner == Owner::Needle && link < kNeedleSkipLinks) return true;
  if (!s.intact(link)) return true;  // a parted link joins nothing: its two ends touch for themselves
  if (c.owner != Owner::Instrument) return false;
  // The links at a node this instrument holds lie in its jaws by construction.
  const int held = grasp.instruments[c.index].grasped_node;
  if (held >= 0 && (link == held || link + 1 == held)) return true;
  // The thread leaves a grip between the jaws: within a jaw's radius (plus the thread's and the
  // skin) of the held node along the thread it is inside the jaws' envelope by construction.
  // Pushed out of one jaw there, it was pulled back in by the link to the held node at every
  // sub-step: a projection-against-stretch cycle at 8 kHz that pumped the knot to 10 m/s and a
  // blow-up (surgeon's knot, seed 1, docs/robustness.md). An option, off: it costs the single
  // throws (environment.hpp).
  if (def.jaws_leave_grip_alone && held >= 0 && object % 3 != 0 &&
      grip_length(held, link) < capsules[object].radius + thread_radius + skin()) {
    return true;
  }
  // Jaws that hold something (a node, the needle) are closed on it: a link in the skin of both
  // jaws, on the inner side of each (between them), is pinched, held by their grip, and not
  // pushed out by both faces (that squeezed the thread between two hard layers closer than its
  // diameter and stretched it to a tear). A wrap round the closed jaws lies on the outer side of
  // both and keeps its contacts.
  const bool pinching = needle_holder == c.index || (def.jaws_hold_pinched_thread && held >= 0);
  return pinching && object % 3 != 0 && pinched_between_jaws(s, link, object);
}

bool Environment::Impl::pinched_between_jaws(const ThreadState& s, int link, int object) const {
  const int jaw0 = object - object % 3 + 1;
  const double reach = capsules[jaw0].radius + thread_radius + skin();
  const Vec3 side0 = link_side(s, link, capsules[jaw0]), side1 = link_side(s, link, capsules[jaw0 + 1]);
  auto near = [&](const Capsule& k) {
    return forces::closest_points(s.position[link], s.position[link + 1], k.a, k.b).distance < reach;
  };
  return side0.dot(side1) < 0 && near(capsules[jaw0]) && near(capsules[jaw0 + 1]);
}

void Environment::Impl::capsule_link_load(ContactPass& pass, int link, int object) {
  const ThreadState& s = pass.s;
  const Capsule& c = capsules[object];
  const double r = thread_radius, skin_width = skin();
  const double reach_extra = 1e-3;  // candidates a little beyond the skin: the projection may need them
  const Vec3& p0 = s.position[link];
  const Vec3& p1 = s.position[link + 1];
  const auto now = forces::closest_points(p0, p1, c.a, c.b);
  const double sweep = std::max((c.a - c.prev_a).norm(), (c.b - c.prev_b).norm());
  if (now.distance - c.radius - r > skin_width + sweep + reach_extra) return;
  const Vec3 side = link_side(s, link, c);
  link_contacts.push_back({link, object, side});
  Vec3 normal = now.p - now.q;
  double gap = normal.dot(side) - c.radius - r;
  if (normal.dot(side) > 0 && normal.norm() > 1e-12) {
    normal.normalize();
    gap = now.distance - c.radius - r;
  } else {
    normal = side - side.dot((c.b - c.a).normalized()) * (c.b - c.a).normalized();  // tunnelled: the start side
    normal.normalize();
  }
  const double depth = skin_width - gap;
  if (depth <= 0) return;
  add_link_load(link, now.s, normal, depth, capsule_velocity(c, now.t), s, pass.is_control, pass.h, pass.implicit,
                c.owner == Owner::Instrument ? &pass.on_instrument[c.index] : nullptr);
  if (c.owner == Owner::Instrument) pass.on_instrument_stiffness[c.index] += def.contact_stiffness;
}

void Environment::Impl::stitch_channel_loads(ContactPass& pass) {
  // The nodes of a complete stitch between its rings are kept inside the pad (track_rings).
  const ThreadState& s = pass.s;
  const double r = thread_radius;
  for (int node = inside_from; node <= inside_to; ++node) {
    if (pass.is_control[node]) continue;
    const BoxDistance d = pad_distance(s.position[node]);
    const double depth = d.distance + r + skin();  // wanted: at least r + skin inside
    if (depth <= 0) continue;
    const int link = node < n - 1 ? node : node - 1;
    add_link_load(link, node < n - 1 ? 0.0 : 1.0, -d.normal, depth, Vec3::Zero(), s, pass.is_control, pass.h, pass.implicit,
                  &pass.pull);
  }
}

void Environment::Impl::ring_loads(ContactPass& pass) {
  // Stitch rings: the thread's point nearest the puncture is held to it by a spring across the
  // thread (the tissue's grip; free along the thread), with friction along the thread from that
  // force plus a constant tissue drag. Soft and implicit: no hard projection (a hard limit fought
  // the link lengths and fed energy into the stiff nylon).
  const ThreadState& s = pass.s;
  for (const Ring& ring : rings) {
    if (!ring.active || ring.link < 0) continue;
    const int link = ring.link;
    RingPoint rp;
    if (!ring_point(s, link, ring.puncture.position, rp)) continue;  // passing to the next link
    const double t = rp.t;
    const Vec3 offset = rp.offset;
    const double k = def.contact_stiffness;
    const double lateral = k * offset.norm();
    const Vec3 tangent = rp.tangent;
    const Vec3 v = (1 - t) * s.velocity[link] + t * s.velocity[link + 1];
    const double v_along = v.dot(tangent);
    const double eps = def.friction_smoothing;
    const double friction = (def.puncture_friction * lateral + def.puncture_drag) / std::sqrt(v_along * v_along + eps * eps);
    const Mat3 across = Mat3::Identity() - outer(tangent);
    const double w[2] = {1 - t, t};
    for (int e = 0; e < 2; ++e) {
      const int node = link + e;
      if (w[e] <= 0 || pass.is_control[node]) continue;
      double ce = friction * w[e];
      if (!pass.implicit) ce = std::min(ce, 0.5 * model->node_mass[node] / pass.h);
      NodeLoad load;
      load.node = node;
      load.force = -(w[e] * k) * offset - ce * outer(tangent) * s.velocity[node];
      load.stiffness = (w[e] * k) * across;
      load.damping = ce * outer(tangent);
      pass.pull -= load.force;
      loads.push_back(load);
    }
  }
}

void Environment::Impl::free_needle_loads(ContactPass& pass) {
  const ThreadState& s = pass.s;
  const double h = pass.h;
  if (!has_needle || needle_holder != kHeldByNone || pass.is_control[0]) return;
  // The free needle rides on node 0: its mass is added there as an implicit inertia (a damping
  // M / h against the node's own start velocity adds exactly M to the solve's mass), with its
  // weight, its fluid damping and its contacts with the pad.
  const NeedleDefinition& nd = *def.needle;
  NodeLoad mass;
  mass.node = 0;
  mass.force = nd.mass * model->gravity - nd.damping_rate * nd.mass * s.velocity[0];
  mass.damping = (nd.mass / h + nd.damping_rate * nd.mass) * Mat3::Identity();
  loads.push_back(mass);
  const Eigen::Isometry3d pose = free_needle_pose(s.position[0]);
  for (const PointLoad& c : needle_contact_loads(pose, s.velocity[0], needle.angular_velocity)) {
    NodeLoad load;
    load.node = 0;
    const Vec3 v = s.velocity[0] + needle.angular_velocity.cross(c.point - s.position[0]);
    load.force = c.force - c.damping * v;
    load.stiffness = c.stiffness;
    load.damping = c.damping;
    pass.pull -= load.force;
    loads.push_back(load);
  }
}

void Environment::Impl::keep_first_substep_reactions(const ContactPass& pass) {
  if (first_substep) {  // one sub-step's worth per step
    pad_pull_accumulator += pass.pull;
    instrument_contact = pass.on_instrument;
    instrument_contact_stiffness = pass.on_instrument_stiffness;
  }
  first_substep = false;
}

std::span<const NodeLoad> Environment::loads() const { return impl_->loads; }

void Environment::project(ThreadState& s, std::span<const Vec3> start, std::span<const char> is_control, double h) {
  Impl& m = *impl_;
  (void)h;
  m.counters.projected = 0;
  const bool free_needle = m.has_needle && m.has_pad && m.needle_holder == kHeldByNone && !is_control[0];
  if (m.link_contacts.empty() && m.node_contacts.empty() && !free_needle) return;
  const double needle_mass = m.has_needle && m.needle_holder == kHeldByNone ? m.def.needle->mass : 0.0;
  Projection p{s, start, is_control, needle_mass};
  for (int i = 0; i + 1 < m.n; ++i) m.link_length[i] = (s.position[i + 1] - s.position[i]).norm();
  std::fill(m.correction.begin(), m.correction.end(), Vec3::Zero());
  if (free_needle) m.lift_free_needle(p);
  constexpr int kSweeps = 4;
  for (int sweep = 0; sweep < kSweeps; ++sweep) {
    const long before = m.counters.projected;
    m.project_contacts(p);
    if (m.counters.projected == before && (sweep > 0 || before == 0)) break;
    m.restore_link_lengths(p);
  }
  m.project_contacts(p);
  m.drop_approach_velocity(p);
}

double Environment::Impl::inverse_mass(const Projection& p, int i) const {
  if (p.is_control[i]) return 0.0;
  return 1.0 / (model->node_mass[i] + (i == 0 ? p.needle_mass : 0.0));  // node 0 carries a free needle
}

void Environment::Impl::push_link_point(Projection& p, int link, double t, const Vec3& dx_total) {
  // Moves the link point at t by dx_total, mass-weighted over the two nodes.
  const double w0 = (1 - t) * inverse_mass(p, link), w1 = t * inverse_mass(p, link + 1);
  const double denom = (1 - t) * w0 + t * w1;
  if (denom <= 0) return;
  const Vec3 dx0 = (w0 / denom) * dx_total, dx1 = (w1 / denom) * dx_total;
  p.s.position[link] += dx0;
  p.s.position[link + 1] += dx1;
  correction[link] += dx0;
  correction[link + 1] += dx1;
  ++counters.projected;
}

void Environment::Impl::lift_free_needle(Projection& p) {
  // Hard backstop for the needle: its deepest sample no deeper than half a wire radius into the
  // penalty layer.
  ThreadState& s = p.s;
  const Eigen::Isometry3d pose = free_needle_pose(s.position[0]);
  const double floor = 0.25 * def.needle->wire_diameter;
  double deepest = 0;
  Vec3 normal = Vec3::UnitZ();
  for (const Vec3& sample : needle_shape.samples) {
    const BoxDistance d = pad_distance(pose * sample);
    if (floor - d.distance > deepest) {
      deepest = floor - d.distance;
      normal = d.normal;
    }
  }
  if (deepest > 0) {
    s.position[0] += deepest * normal;
    correction[0] += deepest * normal;
    ++counters.projected;
  }
}

void Environment::Impl::project_contacts(Projection& p) {
  project_capsule_contacts(p);
  project_pad_contacts(p);
}

void Environment::Impl::project_capsule_contacts(Projection& p) {
  const ThreadState& s = p.s;
  const double r = thread_radius;
  for (const LinkContact& lc : link_contacts) {
    const Capsule& c = capsules[lc.capsule];
    const auto now = forces::closest_points(s.position[lc.link], s.position[lc.link + 1], c.a, c.b);
    Vec3 normal = now.p - now.q;
    const double along_side = normal.dot(lc.side);
    double gap;
    if (along_side > 0 && now.distance > 1e-12) {
      normal /= now.distance;
      gap = now.distance - c.radius - r;
    } else {
      const Vec3 axis = (c.b - c.a).normalized();
      normal = (lc.side - lc.side.dot(axis) * axis).normalized();
      gap = (now.p - now.q).dot(normal) - c.radius - r;
    }
    if (gap < 0) push_link_point(p, lc.link, now.s, -gap * normal);
  }
}

void Environment::Impl::project_pad_contacts(Projection& p) {
  const ThreadState& s = p.s;
  const double r = thread_radius;
  for (const NodeContact& nc : node_contacts) {
    if (p.is_control[nc.node] || pad_exempt[nc.node]) continue;
    // Box: the side of the nearest face at the step's start (the pad is fixed).
    const BoxDistance before = pad_distance(p.start[nc.node]);
    const BoxDistance now = pad_distance(s.position[nc.node]);
    const Vec3 normal = before.distance > 0 ? before.normal : now.normal;
    const double gap = now.distance > 0 && now.normal.dot(normal) > 0 ? now.distance - r : now.distance - r;
    if (gap >= 0) continue;
    const int link = nc.node < n - 1 ? nc.node : nc.node - 1;
    push_link_point(p, link, nc.node < n - 1 ? 0.0 : 1.0, -gap * (now.distance > 0 ? now.normal : normal));
  }
}

void Environment::Impl::restore_link_lengths(Projection& p) {
  // Every link: a correction at one node is passed along the chain sweep by sweep.
  ThreadState& s = p.s;
  for (int i = 0; i + 1 < n; ++i) {
    const double wa = inverse_mass(p, i), wb = inverse_mass(p, i + 1);
    const Vec3 u = s.position[i + 1] - s.position[i];
    const double length = u.norm();
    if (wa + wb == 0 || length == 0 || !s.intact(i)) continue;
    const Vec3 shift = ((length - link_length[i]) / (length * (wa + wb))) * u;
    s.position[i] += wa * shift;
    s.position[i + 1] -= wb * shift;
    correction[i] += wa * shift;
    correction[i + 1] -= wb * shift;
  }
}

void Environment::Impl::drop_approach_velocity(Projection& p) {
  // Inelastic: a corrected node loses its velocity against the correction.
  ThreadState& s = p.s;
  for (int i = 0; i < n; ++i) {
    const double c = correction[i].norm();
    if (p.is_control[i] || c == 0) continue;
    const Vec3 direction = correction[i] / c;
    const double approach = s.velocity[i].dot(direction);
    if (approach < 0) s.velocity[i] -= approach * direction;
  }
}

const GraspState& Environment::grasp() const { return impl_->grasp; }
bool Environment::has_needle() const { return impl_->has_needle; }
const NeedleState& Environment::needle() const { return impl_->needle; }
const NeedleShape& Environment::needle_shape() const { return impl_->needle_shape; }
int Environment::needle_holder() const { return impl_->needle_holder; }

std::vector<Vec3> Environment::needle_points() const {
  std::vector<Vec3> out;
  if (!impl_->has_needle) return out;
  const Eigen::Isometry3d pose = impl_->needle.pose();
  for (const Vec3& p : impl_->needle_shape.samples) out.push_back(pose * p);
  return out;
}

Vec3 Environment::needle_swage() const { return impl_->needle.pose() * impl_->needle_shape.swage(); }
const std::vector<Puncture>& Environment::punctures() const { return impl_->punctures; }
const PadStatus& Environment::pad() const { return impl_->pad; }
const EnvironmentCounters& Environment::counters() const { return impl_->counters; }

}  // namespace lapknot::physics
