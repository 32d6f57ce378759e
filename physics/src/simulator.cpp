#include "lapknot/physics/simulator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "lapknot/physics/environment.hpp"
#include "lapknot/physics/forces.hpp"

namespace lapknot::physics {

using Mat3 = Eigen::Matrix3d;

namespace {
// The most links one jerk may part before its step counts as failed (step): two
// sides of a grip, a bite and one more.
constexpr int kMaxTearsPerStep = 8;
}  // namespace

std::string_view to_string(Integrator integrator) {
  switch (integrator) {
    case Integrator::SemiImplicitEuler: return "semi-implicit-euler";
    case Integrator::ImplicitEuler: return "implicit-euler";
  }
  return "?";
}

std::string_view to_string(StepStatus status) {
  switch (status) {
    case StepStatus::Ok: return "ok";
    case StepStatus::NonFinite: return "non-finite";
    case StepStatus::BlowUp: return "blow-up";
    case StepStatus::SolverFailed: return "solver-failed";
  }
  return "?";
}

namespace {
class StageTimer {
 public:
  StageTimer(StageProfile& profile, Stage stage) : profile_(profile), stage_(stage), start_(Clock::now()) {}
  ~StageTimer() { profile_.seconds[stage_] += std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  using Clock = std::chrono::steady_clock;
  StageProfile& profile_;
  Stage stage_;
  Clock::time_point start_;
};

bool finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }
}  // namespace

Simulator::Simulator(ThreadModel model, SimulatorOptions options)
    : model_(std::move(model)), options_(options), n_(model_.node_count) {
  const auto n = static_cast<std::size_t>(n_);
  force_.assign(n, Vec3::Zero());
  torque_.assign(n, 0.0);
  stiff_times_v_.assign(n, Vec3::Zero());
  rhs_.assign(n, Vec3::Zero());
  torsion_rhs_.assign(n, 0.0);
  if (options_.integrator == Integrator::ImplicitEuler) {
    system_ = BlockBandedSpd(n_);
    if (model_.terms.twist) torsion_system_ = BandedSpd(n_, 1);
  }
  is_control_.assign(n, 0);
  torsion_driven_.assign(n, 0);
  start_position_.assign(n, Vec3::Zero());
  start_velocity_.assign(n, Vec3::Zero());
  start_torsion_.assign(n, 0.0);
  start_torsion_rate_.assign(n, 0.0);
  newton_velocity_.assign(n, Vec3::Zero());
  correction_.assign(n, Vec3::Zero());
  link_target_.assign(n > 0 ? n - 1 : 0, 0.0);
  step_position_.assign(n, Vec3::Zero());
  step_velocity_.assign(n, Vec3::Zero());
  step_torsion_.assign(n, 0.0);
  step_torsion_rate_.assign(n, 0.0);
  substep_controls_.reserve(n);
  explicit_dt_max_ = explicit_stability_limit(model_).dt_max;
  control_forces_.reserve(n);
  if (model_.terms.self_contact && model_.link_count() >= 1) {
    tree_ = SphereTree(model_.link_count());
    pairs_.reserve(8 * n);
    swept_pairs_.reserve(8 * n);
    contacts_.reserve(8 * n);
    projection_pairs_.reserve(8 * n);
  }
}

StepReport Simulator::substep(ThreadState& s, std::span<const ControlNode> controls, double h) {
  std::copy(s.position.begin(), s.position.end(), start_position_.begin());
  std::copy(s.velocity.begin(), s.velocity.end(), start_velocity_.begin());
  std::copy(s.torsion.begin(), s.torsion.end(), start_torsion_.begin());
  std::copy(s.torsion_rate.begin(), s.torsion_rate.end(), start_torsion_rate_.begin());
  const double start_time = s.time;
  if (environment_) environment_->save(Environment::Checkpoint::Substep);

  auto restore = [&](StepReport report) {
    if (environment_) environment_->restore(Environment::Checkpoint::Substep);
    std::copy(start_position_.begin(), start_position_.end(), s.position.begin());
    std::copy(start_velocity_.begin(), start_velocity_.end(), s.velocity.begin());
    std::copy(start_torsion_.begin(), start_torsion_.end(), s.torsion.begin());
    std::copy(start_torsion_rate_.begin(), start_torsion_rate_.end(), s.torsion_rate.begin());
    s.time = start_time;
    for (auto& f : control_forces_) f.setZero();
    return report;
  };

  { StageTimer t(profile_, kControls); stage_controls(s, controls, h); }
  if (model_.terms.self_contact) {
    { StageTimer t(profile_, kRefit); fit_leaves(s, false); tree_.refit(); }
    { StageTimer t(profile_, kCollide); stage_collide(s); }
  } else {
    min_link_distance_ = std::numeric_limits<double>::infinity();
  }
  if (environment_) {
    StageTimer t(profile_, kCollide);
    environment_->collide(s, is_control_, h, options_.integrator == Integrator::ImplicitEuler);
  }
  { StageTimer t(profile_, kForces); stage_forces(s, controls, h); }
  for (int i = 0; i < n_; ++i) {
    if (!finite(force_[i]) || !std::isfinite(torque_[i])) return restore({StepStatus::NonFinite, "forces", i});
  }
  {
    StageTimer t(profile_, kSolve);
    if (!stage_solve(s, controls, h)) return restore({StepStatus::SolverFailed, "solve", -1});
  }
  if (model_.terms.self_contact && model_.self_friction > 0) {
    StageTimer t(profile_, kFriction);
    if (!stage_friction(s, h)) return restore({StepStatus::SolverFailed, "friction", -1});
  }
  { StageTimer t(profile_, kIntegrate); stage_integrate(s, h); }
  if (model_.terms.self_contact && model_.terms.contact_projection) {
    StageTimer t(profile_, kProject);
    stage_project(s);
  }
  if (environment_) {
    StageTimer t(profile_, kProject);
    environment_->project(s, start_position_, is_control_, h);
  }
  if (model_.terms.self_contact && model_.terms.contact_projection && options_.pass_through_guard) {
    StageTimer t(profile_, kCheck);
    passed_through_ = any_pass_through(s);
  }
  s.time = start_time + h;
  StepReport report;
  {
    StageTimer t(profile_, kCheck);
    report = stage_check(s);
    if (report.status == StepStatus::Ok) {
      for (std::size_t k = 0; k < controls.size(); ++k) {
        if (controls[k].kind == ControlNode::Kind::Pose) control_forces_[k] = node_force(s, controls[k].node);
      }
    }
  }
  ++profile_.substeps;
  if (report.status != StepStatus::Ok) return restore(report);
  return report;
}

StepReport Simulator::step(ThreadState& s, std::span<const ControlNode> controls, double dt) {
  ++profile_.steps;
  last_break_ = {};
  newton_iterations_ = options_.newton_iterations;
  if (environment_) environment_->save(Environment::Checkpoint::Step);
  StepReport report = advance(s, controls, dt);
  if (report.status == StepStatus::Ok) {
    part_overloaded_link(s);
    return report;
  }
  // advance() left the thread as it was at the step's start; the environment goes back with it.
  if (environment_) environment_->restore(Environment::Checkpoint::Step);
  const bool can_retry = options_.integrator == Integrator::ImplicitEuler &&
                         options_.retry_newton_iterations > options_.newton_iterations;
  if (!can_retry) return report;
  // The retry: the nonlinear solve, from the smallest sub-step up (advance() doubles it again
  // while the motion allows), still split on failure down to dt / max_substeps.
  ++profile_.retries;
  newton_iterations_ = options_.retry_newton_iterations;
  const int hint = substeps_hint_;
  substeps_hint_ = std::max(1, options_.max_substeps);
  retrying_ = true;
  report = advance(s, controls, dt);
  retrying_ = false;
  newton_iterations_ = options_.newton_iterations;
  if (report.status == StepStatus::Ok) {
    ++profile_.recovered;
    part_overloaded_link(s);
  } else {
    substeps_hint_ = hint;  // a failed step changes nothing
    if (environment_) environment_->restore(Environment::Checkpoint::Step);
    // Torn by the jerk: each link the failed step stretched past the blow-up strain under more
    // than the breaking load parts at the step's start, and the step is taken again. A hand that
    // yanks a thread held on both sides of a grip (the other hand's grip, a bite) overloads both
    // sides: the step taken again with the first link parted fails on the next one, so up to
    // kMaxTearsPerStep links part before the step counts as failed.
    std::array<int, kMaxTearsPerStep> torn_links{};
    int torn_count = 0;
    StepReport failed = report;
    while (options_.breakage && options_.tear_on_blowup && model_.breaking_load > 0 && failed.status == StepStatus::BlowUp &&
           failed.link >= 0 && failed.tension > model_.breaking_load && s.intact(failed.link) &&
           torn_count < kMaxTearsPerStep) {
      torn_links[torn_count++] = failed.link;
      s.parted.insert(std::upper_bound(s.parted.begin(), s.parted.end(), failed.link), failed.link);
      const StepReport torn = advance(s, controls, dt);
      if (torn.status == StepStatus::Ok) {
        s.overload_steps = 0;
        last_break_ = {torn_links[0], report.tension, s.time};
        return torn;
      }
      substeps_hint_ = hint;
      if (environment_) environment_->restore(Environment::Checkpoint::Step);
      failed = torn;
    }
    // Not even torn: the step changes nothing.
    for (int k = 0; k < torn_count; ++k) s.parted.erase(std::find(s.parted.begin(), s.parted.end(), torn_links[k]));
  }
  return report;
}

StepReport Simulator::advance(ThreadState& s, std::span<const ControlNode> controls, double dt) {
  const bool explicit_capped = options_.integrator == Integrator::SemiImplicitEuler && options_.explicit_auto_substeps;
  const bool adaptive = options_.adaptive_substeps && model_.terms.self_contact;
  if (!adaptive && !explicit_capped && !retrying_) {
    last_substeps_ = 1;
    const StepReport report = substep(s, controls, dt);
    if (substep_observer_ && report.status == StepStatus::Ok) substep_observer_(s);
    return report;
  }
  // Keep the step's start: control poses are interpolated from it, and a sub-step that moves too
  // far is undone from the copy substep() keeps of its own start.
  std::copy(s.position.begin(), s.position.end(), step_position_.begin());
  std::copy(s.torsion.begin(), s.torsion.end(), step_torsion_.begin());
  std::copy(s.velocity.begin(), s.velocity.end(), step_velocity_.begin());
  std::copy(s.torsion_rate.begin(), s.torsion_rate.end(), step_torsion_rate_.begin());
  const double step_time = s.time;
  double h_cap = dt;
  if (explicit_capped) h_cap = std::min(h_cap, 0.8 * explicit_dt_max_);
  const double h_min = dt / options_.max_substeps;
  const double h_floor = h_min / std::max(1, options_.pass_through_splits);
  double h = std::min(h_cap, dt / std::max(1, substeps_hint_));
  const double allowed = options_.max_substep_motion * model_.diameter;
  double done = 0;
  int taken = 0;
  while (done < dt * (1 - 1e-12)) {
    h = std::min({h, h_cap, dt - done});
    const double f = (done + h) / dt;
    substep_controls_.assign(controls.begin(), controls.end());
    for (ControlNode& c : substep_controls_) {
      if (c.kind != ControlNode::Kind::Pose) continue;
      c.position = step_position_[c.node] + f * (c.position - step_position_[c.node]);
      if (c.drives_torsion) c.torsion = step_torsion_[c.node] + f * (c.torsion - step_torsion_[c.node]);
    }
    passed_through_ = false;
    const StepReport report = substep(s, substep_controls_, h);
    const bool ok = report.status == StepStatus::Ok;
    const double motion = adaptive && ok ? pair_motion_ : 0.0;
    const bool too_far = adaptive && motion > allowed;
    const bool crossed = adaptive && ok && passed_through_;
    if (((!ok || too_far) && h > h_min * (1 + 1e-9)) || (crossed && h > h_floor * (1 + 1e-9))) {
      // Undo and split (substep() restored the state itself on failure).
      if (report.status == StepStatus::Ok) {
        if (environment_) environment_->restore(Environment::Checkpoint::Substep);
        std::copy(start_position_.begin(), start_position_.end(), s.position.begin());
        std::copy(start_velocity_.begin(), start_velocity_.end(), s.velocity.begin());
        std::copy(start_torsion_.begin(), start_torsion_.end(), s.torsion.begin());
        std::copy(start_torsion_rate_.begin(), start_torsion_rate_.end(), s.torsion_rate.begin());
        s.time -= h;
        --profile_.substeps;
      }
      ++profile_.rejected;
      h = std::max(crossed && h <= h_min * (1 + 1e-9) ? h_floor : h_min, 0.5 * h);
      continue;
    }
    if (crossed) ++profile_.pass_throughs;
    if (report.status != StepStatus::Ok) {
      // Failed at the smallest sub-step: the whole step is undone, also the sub-steps it had
      // already taken (the state is as it was when step() was called, as the header says).
      std::copy(step_position_.begin(), step_position_.end(), s.position.begin());
      std::copy(step_velocity_.begin(), step_velocity_.end(), s.velocity.begin());
      std::copy(step_torsion_.begin(), step_torsion_.end(), s.torsion.begin());
      std::copy(step_torsion_rate_.begin(), step_torsion_rate_.end(), s.torsion_rate.begin());
      s.time = step_time;
      last_substeps_ = taken;
      return report;
    }
    done += h;
    ++taken;
    if (substep_observer_) substep_observer_(s);
    if (adaptive && motion < 0.25 * allowed) h *= 2;
  }
  last_substeps_ = taken;
  substeps_hint_ = std::max(1, taken / 2);
  return {};
}

void Simulator::stage_controls(ThreadState& s, std::span<const ControlNode> controls, double h) {
  std::fill(is_control_.begin(), is_control_.end(), 0);
  std::fill(torsion_driven_.begin(), torsion_driven_.end(), 0);
  control_forces_.assign(controls.size(), Vec3::Zero());
  for (const ControlNode& c : controls) {
    if (c.kind != ControlNode::Kind::Pose) continue;
    is_control_[c.node] = 1;
    s.velocity[c.node] = (c.position - s.position[c.node]) / h;
    s.position[c.node] = c.position;
    if (c.drives_torsion && model_.terms.twist) {
      torsion_driven_[c.node] = 1;
      s.torsion_rate[c.node] = (c.torsion - s.torsion[c.node]) / h;
      s.torsion[c.node] = c.torsion;
    }
  }
}

void Simulator::fit_leaves(const ThreadState& s, bool swept) {
  // Leaves are inflated so that spheres overlap whenever the centre lines come within one
  // diameter plus the force range (collide) or the minimum gap over the swept step (project).
  // Swept leaves get one more diameter: the projection's own corrections move links, and a link
  // pushed out of one contact must still see its neighbours.
  const double pad = swept ? 0.5 * model_.min_gap_fraction * model_.diameter + model_.diameter
                           : 0.5 * (model_.diameter + model_.contact_range);
  for (int i = 0; i < model_.link_count(); ++i) {
    const Vec3& a = s.position[i];
    const Vec3& b = s.position[i + 1];
    if (!s.intact(i)) {
      tree_.set_leaf(i, a, pad);  // joins nothing; its pairs are dropped (drop_parted_pairs)
      continue;
    }
    const Vec3 centre = 0.5 * (a + b);
    double radius = 0.5 * (b - a).norm();
    if (swept) {
      radius = std::max({radius, (start_position_[i] - centre).norm(), (start_position_[i + 1] - centre).norm()});
    }
    tree_.set_leaf(i, centre, radius + pad);
  }
}

void Simulator::stage_collide(const ThreadState& s) {
  pairs_.clear();
  contacts_.clear();
  tree_.find_self_pairs(pairs_, model_.contact_skip);
  drop_parted_pairs(s, pairs_);
  min_link_distance_ = std::numeric_limits<double>::infinity();
  const double reach = model_.diameter + model_.contact_range;
  for (const LinkPair& p : pairs_) {
    const auto c = forces::closest_points(s.position[p.a], s.position[p.a + 1], s.position[p.b], s.position[p.b + 1]);
    min_link_distance_ = std::min(min_link_distance_, c.distance);
    if (c.distance >= reach || c.distance <= 0) continue;
    contacts_.push_back({p.a, p.b, c.s, c.t, (c.q - c.p) / c.distance, c.distance});
  }
}

// The thread's force terms, each written once: stage_forces adds every element's force (and, for the
// implicit solve, its stiffness) to every node; node_force adds the same elements' forces on one node,
// in the same order.
forces::StretchResult Simulator::link_stretch(const ThreadState& s, int link) const {
  return forces::stretch(s.position[link], s.position[link + 1], model_.link_rest_length[link], model_.stretch_stiffness[link]);
}

bool Simulator::bends(const ThreadState& s, int vertex) const {
  return model_.bend_stiffness[vertex] != 0 && s.intact(vertex - 1) && s.intact(vertex);
}

forces::BendResult Simulator::vertex_bend(const ThreadState& s, int vertex) const {
  return forces::bend(s.position[vertex - 1], s.position[vertex], s.position[vertex + 1], model_.bend_stiffness[vertex]);
}

Vec3 Simulator::vertex_twist_coupling(const ThreadState& s, int vertex) const {
  const int v = vertex;
  return forces::twist_coupling(s.position[v] - s.position[v - 1], s.position[v + 1] - s.position[v], s.torsion[v + 1] - s.torsion[v],
                                model_.twist_coupling_stiffness[v], model_.link_rest_length[v]);
}

double Simulator::link_damping(int link) const {
  return model_.internal_damping * 0.5 * (model_.node_mass[link] + model_.node_mass[link + 1]);
}

forces::ContactResult Simulator::contact_push(double distance) const {
  const ThreadModel& m = model_;
  return forces::capped_contact(distance, m.diameter, m.contact_strength, m.contact_decay, m.min_gap_fraction * m.diameter);
}

void Simulator::add_stiffness(const ThreadState& s, int a, int b, const Mat3& k, double h) {
  // The velocity of a node as the stiffness right-hand side sees it: control nodes have already
  // reached their new pose, so they contribute no further motion within the step.
  auto free_velocity = [&](int i) -> Vec3 { return is_control_[i] ? Vec3::Zero() : s.velocity[i]; };
  system_.add(a, b, (h * h) * k);
  stiff_times_v_[a].noalias() += k * free_velocity(b);
  if (a != b) stiff_times_v_[b].noalias() += k.transpose() * free_velocity(a);
}

void Simulator::stage_forces(const ThreadState& s, std::span<const ControlNode> controls, double h) {
  const bool implicit = options_.integrator == Integrator::ImplicitEuler;
  std::fill(force_.begin(), force_.end(), Vec3::Zero());
  if (implicit) {
    system_.set_zero();
    system_factorized_ = false;
    std::fill(stiff_times_v_.begin(), stiff_times_v_.end(), Vec3::Zero());
    for (int i = 0; i < n_; ++i) system_.add_diagonal(i, model_.node_mass[i]);
  }
  const TermSwitches& terms = model_.terms;
  if (terms.gravity) add_gravity();
  if (terms.stretch) add_stretch(s, implicit, h);
  if (terms.bend) add_bend(s, implicit, h);
  if (terms.twist) add_twist(s);
  if (terms.damping) add_damping(s, implicit, h);
  contact_energy_ = 0;
  if (terms.self_contact) add_self_contact(s, implicit, h);
  add_control_forces(controls);
  if (environment_) add_environment_loads(s, implicit, h);
}

void Simulator::add_gravity() {
  for (int i = 0; i < n_; ++i) force_[i] += model_.node_mass[i] * model_.gravity;
}

void Simulator::add_stretch(const ThreadState& s, bool implicit, double h) {
  for (int i = 0; i + 1 < n_; ++i) {
    if (!s.intact(i)) continue;
    const auto r = link_stretch(s, i);
    force_[i + 1] += r.force_on_b;
    force_[i] -= r.force_on_b;
    if (implicit) {
      add_stiffness(s, i, i, r.stiffness, h);
      add_stiffness(s, i + 1, i + 1, r.stiffness, h);
      add_stiffness(s, i + 1, i, -r.stiffness, h);
    }
  }
}

void Simulator::add_bend(const ThreadState& s, bool implicit, double h) {
  for (int i = 1; i + 1 < n_; ++i) {
    if (!bends(s, i)) continue;
    const auto r = vertex_bend(s, i);
    for (int a = 0; a < 3; ++a) force_[i - 1 + a] += r.force[a];
    if (!implicit) continue;
    // Blocks k J_a^T J_b; the J blocks are symmetric (scaled projections).
    const double kb = model_.bend_stiffness[i];
    Mat3 scaled[3];
    for (int a = 0; a < 3; ++a) scaled[a] = kb * r.jacobian[a];
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b <= a; ++b) {
        Mat3 block;
        block.noalias() = scaled[a] * r.jacobian[b];
        add_stiffness(s, i - 1 + a, i - 1 + b, block, h);
      }
    }
  }
}

void Simulator::add_twist(const ThreadState& s) {
  std::fill(torque_.begin(), torque_.end(), 0.0);
  for (int i = 0; i + 1 < n_; ++i) {
    if (!s.intact(i)) continue;
    const double tau = forces::torsion_torque_on_a(s.torsion[i], s.torsion[i + 1], model_.torsion_stiffness[i]);
    torque_[i] += tau;
    torque_[i + 1] -= tau;
  }
  if (!model_.terms.twist_coupling) return;
  for (int i = 1; i + 1 < n_; ++i) {
    if (!s.intact(i - 1) || !s.intact(i)) continue;
    const Vec3 f = vertex_twist_coupling(s, i);
    force_[i - 1] += f;
    force_[i] -= f;
  }
}

void Simulator::add_damping(const ThreadState& s, bool implicit, double h) {
  const ThreadModel& m = model_;
  for (int i = 0; i < n_; ++i) {
    const double c = m.environment_damping * m.node_mass[i];
    force_[i] -= c * s.velocity[i];
    if (implicit) system_.add_diagonal(i, h * c);
  }
  if (m.internal_damping > 0) {
    for (int i = 0; i + 1 < n_; ++i) {
      if (!s.intact(i)) continue;
      // Relative-velocity damping between linked nodes. The paper's eq. (9) writes the internal
      // term with the two neighbours' velocities only (v_i - v_{i-2} on node i-1), which is
      // skew-symmetric and dissipates nothing; the Laplacian form here is dissipative.
      const double c = link_damping(i);
      const Vec3 f = c * (s.velocity[i + 1] - s.velocity[i]);
      force_[i] += f;
      force_[i + 1] -= f;
      if (implicit) {
        system_.add_diagonal(i, h * c);
        system_.add_diagonal(i + 1, h * c);
        system_.add(i + 1, i, -h * c * Mat3::Identity());
      }
    }
  }
  if (!m.terms.twist) return;
  for (int i = 0; i < n_; ++i) torque_[i] -= m.torsion_environment_damping * m.node_inertia[i] * s.torsion_rate[i];
  if (m.torsion_internal_damping > 0) {
    for (int i = 0; i + 1 < n_; ++i) {
      if (!s.intact(i)) continue;
      const double c = m.torsion_internal_damping * 0.5 * (m.node_inertia[i] + m.node_inertia[i + 1]);
      const double t = c * (s.torsion_rate[i + 1] - s.torsion_rate[i]);
      torque_[i] += t;
      torque_[i + 1] -= t;
    }
  }
}

void Simulator::add_self_contact(const ThreadState& s, bool implicit, double h) {
  for (Contact& c : contacts_) {
    const auto r = contact_push(c.distance);
    c.force = r.magnitude;
    contact_energy_ += r.energy;
    const Vec3 f = r.magnitude * c.normal;  // on link b, away from link a
    force_[c.link_a] -= (1 - c.s) * f;
    force_[c.link_a + 1] -= c.s * f;
    force_[c.link_b] += (1 - c.t) * f;
    force_[c.link_b + 1] += c.t * f;
    if (!implicit) continue;
    // The contact stiffness k g g^T (g = [-(1-s), -s, 1-t, t] along the normal) couples
    // distant nodes and would break the band. Its block-diagonal majorant
    // diag(|g_i| sum|g_j|) k n n^T (sum |g_j| = 2) is PSD, at least as stiff in every
    // direction, and banded: the contact is then treated at least as implicitly as exactly,
    // which keeps it stable at haptic dt (a merely diagonal w_i^2 part would leave the
    // relative mode oscillating with period two).
    const Mat3 nn = (2 * r.stiffness) * c.normal * c.normal.transpose();
    add_stiffness(s, c.link_a, c.link_a, (1 - c.s) * nn, h);
    add_stiffness(s, c.link_a + 1, c.link_a + 1, c.s * nn, h);
    add_stiffness(s, c.link_b, c.link_b, (1 - c.t) * nn, h);
    add_stiffness(s, c.link_b + 1, c.link_b + 1, c.t * nn, h);
  }
}

void Simulator::add_control_forces(std::span<const ControlNode> controls) {
  for (const ControlNode& c : controls) {
    if (c.kind == ControlNode::Kind::Force) force_[c.node] += c.force;
  }
}

void Simulator::add_environment_loads(const ThreadState& s, bool implicit, double h) {
  // Contacts and friction of the environment: force, and stiffness and damping for the solve.
  for (const NodeLoad& load : environment_->loads()) {
    if (is_control_[load.node]) continue;
    force_[load.node] += load.force;
    if (implicit) {
      system_.add(load.node, load.node, (h * h) * load.stiffness + h * load.damping);
      stiff_times_v_[load.node].noalias() += load.stiffness * s.velocity[load.node];
    }
  }
}

bool Simulator::stage_solve(ThreadState& s, std::span<const ControlNode> controls, double h) {
  const ThreadModel& m = model_;
  if (options_.integrator == Integrator::SemiImplicitEuler) {
    for (int i = 0; i < n_; ++i) {
      if (!is_control_[i]) s.velocity[i] += h * force_[i] / m.node_mass[i];
    }
    if (m.terms.twist) {
      for (int i = 0; i < n_; ++i) {
        if (!torsion_driven_[i]) s.torsion_rate[i] += h * torque_[i] / m.node_inertia[i];
      }
    }
    return true;
  }
  for (int i = 0; i < n_; ++i) {
    if (is_control_[i]) {
      system_.pin(i);
      rhs_[i].setZero();
    } else {
      rhs_[i] = h * force_[i] - h * h * stiff_times_v_[i];
    }
  }
  if (!(system_factorized_ = system_.factorize())) return false;
  system_.solve(rhs_.data());
  for (int i = 0; i < n_; ++i) {
    if (!is_control_[i]) s.velocity[i] += rhs_[i];
  }
  if (newton_iterations_ > 1 && !newton_refine(s, controls, h)) return false;

  if (m.terms.twist) {
    // Torsion springs are linear, so one backward Euler solve is exact.
    torsion_system_.set_zero();
    const double ce = m.terms.damping ? m.torsion_environment_damping : 0;
    const double ci = m.terms.damping ? m.torsion_internal_damping : 0;
    for (int i = 0; i < n_; ++i) {
      torsion_system_.add(i, i, m.node_inertia[i] * (1 + h * ce));
      torsion_rhs_[i] = h * torque_[i];
    }
    for (int i = 0; i + 1 < n_; ++i) {
      if (!s.intact(i)) continue;
      const double k = h * h * m.torsion_stiffness[i];
      const double c = h * ci * 0.5 * (m.node_inertia[i] + m.node_inertia[i + 1]);
      torsion_system_.add(i, i, k + c);
      torsion_system_.add(i + 1, i + 1, k + c);
      torsion_system_.add(i + 1, i, -k - c);
      const double wi = torsion_driven_[i] ? 0 : s.torsion_rate[i];
      const double wj = torsion_driven_[i + 1] ? 0 : s.torsion_rate[i + 1];
      torsion_rhs_[i] -= h * k * (wi - wj);
      torsion_rhs_[i + 1] -= h * k * (wj - wi);
    }
    for (int i = 0; i < n_; ++i) {
      if (torsion_driven_[i]) {
        torsion_system_.pin(i);
        torsion_rhs_[i] = 0;
      }
    }
    if (!torsion_system_.factorize()) return false;
    torsion_system_.solve(torsion_rhs_.data());
    for (int i = 0; i < n_; ++i) {
      if (!torsion_driven_[i]) s.torsion_rate[i] += torsion_rhs_[i];
    }
  }
  return true;
}

bool Simulator::newton_refine(ThreadState& s, std::span<const ControlNode> controls, double h) {
  // Further Newton iterations on the backward Euler residual R(v) = M (v - v0) - h f(x0 + h v, v),
  // evaluated at the current iterate (contacts stay those found at the step's start). The reported
  // control forces stay those of the first evaluation: the paper feeds back the force at the new
  // control pose and the old free pose. correction_ holds the last update, to undo it.
  std::vector<Vec3>& x0 = newton_velocity_;  // scratch: positions at the start of the solve
  std::copy(s.position.begin(), s.position.end(), x0.begin());
  double previous_residual = std::numeric_limits<double>::infinity();
  bool ok = true;
  // Each pass evaluates the residual at the iterate; the last pass only checks the last update.
  for (int iteration = 1; iteration <= newton_iterations_; ++iteration) {
    for (int i = 0; i < n_; ++i) {
      if (!is_control_[i]) s.position[i] = x0[i] + h * s.velocity[i];
    }
    stage_forces(s, controls, h);
    double residual = 0;
    for (int i = 0; i < n_; ++i) {
      if (is_control_[i]) {
        rhs_[i].setZero();
        system_.pin(i);
        continue;
      }
      rhs_[i] = h * force_[i] - model_.node_mass[i] * (s.velocity[i] - start_velocity_[i]);
      residual += rhs_[i].squaredNorm() / model_.node_mass[i];
    }
    if (!(residual < previous_residual)) {
      if (iteration > 1) {
        for (int i = 0; i < n_; ++i) s.velocity[i] -= correction_[i];
      }
      break;
    }
    previous_residual = residual;
    if (iteration == newton_iterations_) break;
    if (!(system_factorized_ = system_.factorize())) {
      ok = false;
      break;
    }
    system_.solve(rhs_.data());
    for (int i = 0; i < n_; ++i) {
      correction_[i] = is_control_[i] ? Vec3::Zero() : rhs_[i];
      s.velocity[i] += correction_[i];
    }
  }
  std::copy(x0.begin(), x0.end(), s.position.begin());
  return ok;
}

bool Simulator::stage_friction(ThreadState& s, double h) {
  // Coulomb friction between touching links, as impulses on the solved velocities before they move
  // the nodes. Each contact k may apply a tangential impulse lambda_k (|lambda_k| <= mu F_n h, F_n
  // its normal force at the step's start) between its two contact points; the thread answers an
  // impulse through the step's own system matrix (A dv = U lambda), so stopping a contact point
  // moves the stiff thread around it as the solve would, instead of tearing a node away from its
  // neighbours. With W = U^T A^-1 U (the contacts' Delassus matrix, one solve per contact and
  // tangent direction), projected Gauss-Seidel finds the impulses that stop every contact's slip
  // within its friction cone; one last solve applies them. Impulses come in opposite pairs on the
  // two links, so momentum is kept, and they only reduce slip, so they remove energy. The penalty
  // force's banded majorant cannot be used here: it would damp the knot's motion as a whole, not
  // only the slip.
  gather_friction_contacts(h);
  if (friction_.empty()) return true;
  const bool implicit = options_.integrator == Integrator::ImplicitEuler;
  // After Newton iterations system_ holds the matrix of their last iterate, assembled but not
  // factorised: solving with it would answer the impulses through stale factors mixed with raw
  // entries (a drape held by mu = 0.4 then slid 5-9 times further than allowed). Its factors
  // are the step's own system at the velocities friction corrects.
  if (implicit && !system_factorized_ && !(system_factorized_ = system_.factorize())) return false;
  if (implicit) {
    assemble_delassus_banded();
  } else {
    assemble_delassus_lumped();
  }
  solve_friction_impulses(s);
  apply_friction_impulses(s);
  return true;
}

void Simulator::gather_friction_contacts(double h) {
  // The contacts pressed harder than a thousandth of the contact strength, with a free node.
  const double mu = model_.self_friction;
  friction_.clear();
  const double smallest = 1e-3 * model_.contact_strength;
  for (const Contact& c : contacts_) {
    if (c.force <= smallest) continue;
    FrictionContact f;
    f.nodes = {c.link_a, c.link_a + 1, c.link_b, c.link_b + 1};
    f.w = {-(1 - c.s), -c.s, 1 - c.t, c.t};
    bool free = false;
    for (int j = 0; j < 4; ++j) free = free || !is_control_[f.nodes[j]];
    if (!free) continue;
    const Vec3 helper = std::abs(c.normal.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
    f.tangent[0] = c.normal.cross(helper).normalized();
    f.tangent[1] = c.normal.cross(f.tangent[0]);
    f.limit = mu * c.force * h;
    friction_.push_back(f);
  }
}

void Simulator::respond_to_impulses() {
  // rhs_ = A^-1 rhs_ (free nodes; control nodes do not move).
  for (int i = 0; i < n_; ++i) {
    if (is_control_[i]) rhs_[i].setZero();
  }
  if (options_.integrator == Integrator::ImplicitEuler) {
    system_.solve(rhs_.data());
  } else {
    for (int i = 0; i < n_; ++i) rhs_[i] /= model_.node_mass[i];
  }
}

void Simulator::add_friction_impulse(const FrictionContact& f, int direction, double amount) {
  for (int j = 0; j < 4; ++j) rhs_[f.nodes[j]] += (amount * f.w[j]) * f.tangent[direction];
}

double Simulator::friction_slip(const FrictionContact& f, int direction, const Vec3* velocity) {
  double slip = 0;
  for (int j = 0; j < 4; ++j) slip += f.w[j] * f.tangent[direction].dot(velocity[f.nodes[j]]);
  return slip;
}

void Simulator::assemble_delassus_banded() {
  // Each column answers a unit impulse at one contact's four nodes, and is read at every contact's
  // nodes: its solve starts at the first of its own nodes and stops at the lowest node read
  // (BlockBandedSpd::solve_window; the same bits as a whole solve there). kMaxColumns columns at a
  // time, through one pass over the factors.
  const int dim = 2 * static_cast<int>(friction_.size());
  delassus_.assign(static_cast<std::size_t>(dim) * dim, 0.0);
  auto first_node = [](const FrictionContact& f) { return *std::min_element(f.nodes.begin(), f.nodes.end()); };
  int lowest = n_;
  for (const FrictionContact& f : friction_) lowest = std::min(lowest, first_node(f));
  constexpr int kBatch = BlockBandedSpd::kMaxColumns;
  delassus_columns_.resize(static_cast<std::size_t>(kBatch) * n_);
  std::array<Vec3*, kBatch> columns;
  for (int r = 0; r < kBatch; ++r) columns[r] = delassus_columns_.data() + static_cast<std::size_t>(r) * n_;
  for (int col0 = 0; col0 < dim; col0 += kBatch) {
    const int count = std::min(kBatch, dim - col0);
    int first = n_;
    for (int r = 0; r < count; ++r) first = std::min(first, first_node(friction_[(col0 + r) / 2]));
    for (int r = 0; r < count; ++r) {
      Vec3* column = columns[r];
      std::fill(column + lowest, column + n_, Vec3::Zero());  // the forward pass leaves [lowest, first) zero
      const FrictionContact& f = friction_[(col0 + r) / 2];
      for (int j = 0; j < 4; ++j) column[f.nodes[j]] += f.w[j] * f.tangent[(col0 + r) % 2];
      for (int j = 0; j < 4; ++j) {
        if (is_control_[f.nodes[j]]) column[f.nodes[j]].setZero();
      }
    }
    system_.solve_window(columns.data(), count, first, lowest);
    for (int r = 0; r < count; ++r) {
      for (int row = 0; row < dim; ++row) {
        delassus_[static_cast<std::size_t>(row) * dim + col0 + r] = friction_slip(friction_[row / 2], row % 2, columns[r]);
      }
    }
  }
}

void Simulator::assemble_delassus_lumped() {
  // The explicit integrators' system is the lumped mass: one division per column.
  const int dim = 2 * static_cast<int>(friction_.size());
  delassus_.assign(static_cast<std::size_t>(dim) * dim, 0.0);
  for (int col = 0; col < dim; ++col) {
    std::fill(rhs_.begin(), rhs_.end(), Vec3::Zero());
    add_friction_impulse(friction_[col / 2], col % 2, 1.0);
    respond_to_impulses();
    for (int row = 0; row < dim; ++row) delassus_[static_cast<std::size_t>(row) * dim + col] = friction_slip(friction_[row / 2], row % 2, rhs_.data());
  }
}

void Simulator::solve_friction_impulses(const ThreadState& s) {
  // Projected Gauss-Seidel over the contacts: each contact's two impulses solve its own 2x2 block
  // against the others' current impulses, then are cut back to the friction cone.
  const int k_count = static_cast<int>(friction_.size());
  const int dim = 2 * k_count;
  slip_.resize(dim);
  impulse_.assign(dim, 0.0);
  for (int row = 0; row < dim; ++row) slip_[row] = friction_slip(friction_[row / 2], row % 2, s.velocity.data());
  for (int sweep = 0; sweep < options_.friction_iterations; ++sweep) {
    for (int k = 0; k < k_count; ++k) {
      const int r = 2 * k;
      double residual[2];
      for (int d = 0; d < 2; ++d) {
        const double* row = &delassus_[static_cast<std::size_t>(r + d) * dim];
        double sum = slip_[r + d];
        for (int col = 0; col < dim; ++col) sum += row[col] * impulse_[col];
        residual[d] = sum;
      }
      const double a = delassus_[static_cast<std::size_t>(r) * dim + r], b = delassus_[static_cast<std::size_t>(r) * dim + r + 1];
      const double c = delassus_[static_cast<std::size_t>(r + 1) * dim + r], d = delassus_[static_cast<std::size_t>(r + 1) * dim + r + 1];
      const double det = a * d - b * c;
      if (!(det > 0)) continue;
      double x = impulse_[r] - (d * residual[0] - b * residual[1]) / det;
      double y = impulse_[r + 1] - (a * residual[1] - c * residual[0]) / det;
      const double size = std::hypot(x, y), limit = friction_[k].limit;
      if (size > limit) x *= limit / size, y *= limit / size;
      impulse_[r] = x;
      impulse_[r + 1] = y;
    }
  }
}

void Simulator::apply_friction_impulses(ThreadState& s) {
  // One last solve turns the impulses into the free nodes' velocity change.
  const int dim = 2 * static_cast<int>(friction_.size());
  std::fill(rhs_.begin(), rhs_.end(), Vec3::Zero());
  for (int row = 0; row < dim; ++row) add_friction_impulse(friction_[row / 2], row % 2, impulse_[row]);
  respond_to_impulses();
  for (int i = 0; i < n_; ++i) {
    if (!is_control_[i]) s.velocity[i] += rhs_[i];
  }
}

void Simulator::stage_integrate(ThreadState& s, double h) {
  for (int i = 0; i < n_; ++i) {
    if (!is_control_[i]) s.position[i] += h * s.velocity[i];
  }
  if (model_.terms.twist) {
    for (int i = 0; i < n_; ++i) {
      if (!torsion_driven_[i]) s.torsion[i] += h * s.torsion_rate[i];
    }
  }
}

LinkMotion Simulator::pair_motion(const ThreadState& s, int a, int b) const {
  return {{start_position_[a], start_position_[a + 1], start_position_[b], start_position_[b + 1]},
          {s.position[a], s.position[a + 1], s.position[b], s.position[b + 1]}};
}

void Simulator::find_swept_pairs(const ThreadState& s) {
  // The candidate pairs of the whole motion, from the step's start to where the nodes are now.
  fit_leaves(s, true);
  tree_.refit();
  swept_pairs_.clear();
  tree_.find_self_pairs(swept_pairs_, model_.contact_skip);
  drop_parted_pairs(s, swept_pairs_);
}

bool Simulator::any_pass_through(const ThreadState& s) {
  // The candidates of the whole motion, projection included: a correction can move a node further
  // than the swept leaves' margin, next to a link that was not a candidate before it.
  find_swept_pairs(s);
  for (const LinkPair& p : swept_pairs_) {
    if (first_crossing(pair_motion(s, p.a, p.b), meet_distance()).crossed) return true;
  }
  return false;
}

void Simulator::stage_project(ThreadState& s) {
  find_swept_pairs(s);
  measure_pair_motion(s);
  choose_projection_sides(s);
  std::fill(correction_.begin(), correction_.end(), Vec3::Zero());
  for (int i = 0; i + 1 < n_; ++i) link_target_[i] = (s.position[i + 1] - s.position[i]).norm();
  bool touched = false;
  for (int sweep = 0; sweep < options_.projection_iterations; ++sweep) {
    if (!project_contacts(s)) break;
    touched = true;
    restore_link_lengths(s);
  }
  // End on the hard constraint: no crossing matters more than a residual length error, which the
  // stretch springs take up in the next step. Several contacts share nodes in a tight knot, so one
  // pass may leave one violated: repeat contact-only passes until none moves (bounded).
  if (touched) {
    for (int sweep = 0; sweep < options_.projection_iterations && project_contacts(s); ++sweep) {
    }
    stop_corrected_approach(s);
  }
  measure_min_link_distance(s);
}

void Simulator::measure_pair_motion(const ThreadState& s) {
  // How far the links of each candidate pair moved relative to each other (what can make them
  // pass through one another; a rigid motion of the whole thread cannot).
  pair_motion_ = 0;
  for (const LinkPair& p : swept_pairs_) {
    for (int i : {p.a, p.a + 1}) {
      for (int j : {p.b, p.b + 1}) {
        const Vec3 relative = (s.position[i] - start_position_[i]) - (s.position[j] - start_position_[j]);
        pair_motion_ = std::max(pair_motion_, relative.squaredNorm());
      }
    }
  }
  pair_motion_ = std::sqrt(pair_motion_);
}

void Simulator::choose_projection_sides(const ThreadState& s) {
  // The side each pair must end on: the side just before its links first met during the
  // integrated motion, or, when they did not meet, the side they are on now (which may differ from
  // the start's: the lines can pass each other beyond the links' ends). segment_motion.hpp.
  projection_pairs_.clear();
  for (const LinkPair& p : swept_pairs_) {
    const int a = p.a, b = p.b;
    if (!options_.pass_through_guard) {
      const double start = link_orientation(start_position_[a], start_position_[a + 1], start_position_[b], start_position_[b + 1]);
      projection_pairs_.push_back({a, b, start >= 0 ? 1.0 : -1.0, false});
      continue;
    }
    const LinkCrossing crossing = first_crossing(pair_motion(s, a, b), meet_distance());
    double side = crossing.crossed ? crossing.side_before : 0.0;
    if (side == 0) side = link_orientation(s.position[a], s.position[a + 1], s.position[b], s.position[b + 1]) >= 0 ? 1.0 : -1.0;
    projection_pairs_.push_back({a, b, side, crossing.crossed});
  }
}

double Simulator::inverse_mass(int node) const { return is_control_[node] ? 0.0 : 1.0 / model_.node_mass[node]; }

void Simulator::move_projected(ThreadState& s, int node, const Vec3& dx) {
  s.position[node] += dx;
  correction_[node] += dx;
}

bool Simulator::project_contacts(ThreadState& s) {
  // One pass over the pairs: each pair closer than the gap, or on the wrong side, is pushed apart
  // along its normal, its four nodes moved by their inverse masses. True when a node moved.
  const double gap = model_.min_gap_fraction * model_.diameter;
  bool moved = false;
  for (const ProjectionPair& pair : projection_pairs_) {
    const int nodes[4] = {pair.link_a, pair.link_a + 1, pair.link_b, pair.link_b + 1};
    const Vec3& a0 = s.position[nodes[0]];
    const Vec3& b0 = s.position[nodes[2]];
    const Vec3 da = s.position[nodes[1]] - a0, db = s.position[nodes[3]] - b0;
    const auto c = forces::closest_points(a0, a0 + da, b0, b0 + db);
    Vec3 normal;
    if (!projection_normal(pair, a0, b0, da, db, c, gap, normal)) continue;
    const double violation = (c.q - c.p).dot(normal) - gap;
    if (violation >= 0) continue;
    const double w[4] = {-(1 - c.s), -c.s, 1 - c.t, c.t};
    double denom = 0;
    for (int k = 0; k < 4; ++k) denom += w[k] * w[k] * inverse_mass(nodes[k]);
    if (denom <= 0) continue;
    const double lambda = -violation / denom;
    for (int k = 0; k < 4; ++k) move_projected(s, nodes[k], (lambda * w[k] * inverse_mass(nodes[k])) * normal);
    moved = true;
  }
  return moved;
}

bool Simulator::projection_normal(const ProjectionPair& pair, const Vec3& a0, const Vec3& b0, const Vec3& da, const Vec3& db,
                                  const forces::SegmentClosest& c, double gap, Vec3& normal) const {
  // The direction a pair is pushed along: the side it must end on when the links cross (or crossed
  // in the motion), else from one closest point to the other. False when there is none.
  const Vec3 cross = da.cross(db);
  const double cross_norm = cross.norm();
  bool use_side = false;
  if (cross_norm > 1e-6 * da.norm() * db.norm()) {
    const bool interior = c.s > 0 && c.s < 1 && c.t > 0 && c.t < 1;
    // A side flip near the links is a pass-through even when the closest points have slid
    // to a link end (a joint node went through the other link); the lines' own closest
    // points tell whether the flip happened near the links or well beside them.
    const double side_now = cross.dot(b0 - a0) >= 0 ? 1.0 : -1.0;
    if (!interior && side_now != pair.side && c.distance < 2 * gap) {
      const Vec3 r = a0 - b0;
      const double aa = da.squaredNorm(), bb = da.dot(db), ee = db.squaredNorm();
      const double cc = da.dot(r), ff = db.dot(r), denom = aa * ee - bb * bb;
      const double s_line = (bb * ff - cc * ee) / denom, t_line = (aa * ff - bb * cc) / denom;
      use_side = s_line > -0.5 && s_line < 1.5 && t_line > -0.5 && t_line < 1.5;
    }
    use_side = use_side || interior || pair.crossed;
  }
  if (use_side) {
    normal = (pair.side / cross_norm) * cross;  // points from a to b on the start side
  } else if (c.distance > 1e-12) {
    normal = (c.q - c.p) / c.distance;
  } else {
    return false;
  }
  return true;
}

void Simulator::restore_link_lengths(ThreadState& s) {
  // Restores the link lengths the contact corrections disturbed.
  for (int i = 0; i + 1 < n_; ++i) {
    const double wa = inverse_mass(i), wb = inverse_mass(i + 1);
    if (wa + wb == 0 || !s.intact(i)) continue;
    const Vec3 u = s.position[i + 1] - s.position[i];
    const double length = u.norm();
    const double error = length - link_target_[i];
    if (std::abs(error) <= 1e-9 * link_target_[i] || length == 0) continue;
    const Vec3 shift = (error / (length * (wa + wb))) * u;
    move_projected(s, i, wa * shift);
    move_projected(s, i + 1, -wb * shift);
  }
}

void Simulator::stop_corrected_approach(ThreadState& s) {
  // Inelastic: a corrected node loses its velocity against the correction and gains none. The
  // PBD rule v += dx / h would turn a correction of an old violation into a large velocity
  // when h is a small sub-step.
  for (int i = 0; i < n_; ++i) {
    const double c = correction_[i].norm();
    if (is_control_[i] || c == 0) continue;
    const Vec3 direction = correction_[i] / c;
    const double approach = s.velocity[i].dot(direction);
    if (approach < 0) s.velocity[i] -= approach * direction;
  }
}

void Simulator::measure_min_link_distance(const ThreadState& s) {
  min_link_distance_ = std::numeric_limits<double>::infinity();
  for (const ProjectionPair& c : projection_pairs_) {
    const auto now = forces::closest_points(s.position[c.link_a], s.position[c.link_a + 1], s.position[c.link_b],
                                            s.position[c.link_b + 1]);
    min_link_distance_ = std::min(min_link_distance_, now.distance);
  }
}

Vec3 Simulator::node_force(const ThreadState& s, int i) const {
  // Every term acting on node i, at the end of the step: stage_forces' elements that touch node i,
  // in its order. (The paper feeds back the force at the new control pose and the old free pose;
  // with real stiffness that is dominated by the link the control has just stretched before its
  // neighbour could follow: k v dt, about 3 N at 0.5 m/s.)
  const ThreadModel& m = model_;
  Vec3 f = Vec3::Zero();
  if (m.terms.gravity) f += m.node_mass[i] * m.gravity;
  if (m.terms.stretch) {
    if (i > 0 && s.intact(i - 1)) f += link_stretch(s, i - 1).force_on_b;
    if (i + 1 < n_ && s.intact(i)) f -= link_stretch(s, i).force_on_b;
  }
  if (m.terms.bend) {
    for (int v = std::max(1, i - 1); v <= std::min(n_ - 2, i + 1); ++v) {
      if (bends(s, v)) f += vertex_bend(s, v).force[i - v + 1];
    }
  }
  if (m.terms.twist && m.terms.twist_coupling) {
    for (int v = std::max(1, i); v <= std::min(n_ - 2, i + 1); ++v) {
      if (!s.intact(v - 1) || !s.intact(v)) continue;
      const Vec3 t = vertex_twist_coupling(s, v);
      f += (v - 1 == i) ? t : Vec3(-t);
    }
  }
  if (m.terms.damping) {
    f -= m.environment_damping * m.node_mass[i] * s.velocity[i];
    if (m.internal_damping > 0) {
      if (i > 0 && s.intact(i - 1)) f -= link_damping(i - 1) * (s.velocity[i] - s.velocity[i - 1]);
      if (i + 1 < n_ && s.intact(i)) f -= link_damping(i) * (s.velocity[i] - s.velocity[i + 1]);
    }
  }
  if (m.terms.self_contact) {
    // The contacts found at the step's start, measured again where the step left them.
    for (const Contact& c : contacts_) {
      const bool on_a = c.link_a == i || c.link_a + 1 == i, on_b = c.link_b == i || c.link_b + 1 == i;
      if (!on_a && !on_b) continue;
      const auto now = forces::closest_points(s.position[c.link_a], s.position[c.link_a + 1], s.position[c.link_b],
                                              s.position[c.link_b + 1]);
      if (now.distance <= 0) continue;
      const Vec3 push = contact_push(now.distance).magnitude * (now.q - now.p) / now.distance;
      if (on_a) f -= (c.link_a == i ? 1 - now.s : now.s) * push;
      if (on_b) f += (c.link_b == i ? 1 - now.t : now.t) * push;
    }
  }
  return f;
}

StepReport Simulator::stage_check(const ThreadState& s) {
  max_strain_ = 0;
  for (int i = 0; i < n_; ++i) {
    if (!finite(s.position[i]) || !finite(s.velocity[i]) || !std::isfinite(s.torsion[i]) ||
        !std::isfinite(s.torsion_rate[i])) {
      return {StepStatus::NonFinite, "check", i};
    }
    if (s.velocity[i].norm() > options_.blowup_speed) return {StepStatus::BlowUp, "check", i};
  }
  for (int i = 0; i + 1 < n_; ++i) {
    if (!s.intact(i)) continue;
    const double strain = (s.position[i + 1] - s.position[i]).norm() / model_.link_rest_length[i] - 1;
    max_strain_ = std::max(max_strain_, std::abs(strain));
    if (std::abs(strain) > options_.blowup_strain) {
      return {StepStatus::BlowUp, "check", i, i, model_.stretch_stiffness[i] * model_.link_rest_length[i] * strain};
    }
  }
  return {};
}

void Simulator::part_overloaded_link(ThreadState& s) {
  if (!options_.breakage || !(model_.breaking_load > 0) || !model_.terms.stretch) return;
  int worst = -1;
  double highest = model_.breaking_load;
  for (int i = 0; i + 1 < n_; ++i) {
    if (!s.intact(i)) continue;
    const double tension = link_tension(model_, s, i);
    if (tension > highest) {
      highest = tension;
      worst = i;
    }
  }
  if (worst < 0) {
    s.overload_steps = 0;
    return;
  }
  if (++s.overload_steps < std::max(1, options_.breakage_steps)) return;
  s.overload_steps = 0;
  s.parted.insert(std::upper_bound(s.parted.begin(), s.parted.end(), worst), worst);
  last_break_ = {worst, highest, s.time};
}

void Simulator::drop_parted_pairs(const ThreadState& s, std::vector<LinkPair>& pairs) const {
  if (s.parted.empty()) return;
  pairs.erase(std::remove_if(pairs.begin(), pairs.end(), [&](const LinkPair& p) { return !s.intact(p.a) || !s.intact(p.b); }),
              pairs.end());
}

double link_tension(const ThreadModel& model, const ThreadState& state, int link) {
  const double length = (state.position[link + 1] - state.position[link]).norm();
  return model.stretch_stiffness[link] * (length - model.link_rest_length[link]);
}

}  // namespace lapknot::physics
