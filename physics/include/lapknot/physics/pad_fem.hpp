#pragma once
// A deformable block of pad around the slit (issue 29.3): co-rotational linear FEM on linear
// tetrahedra, lumped mass, Rayleigh damping, implicit backward Euler with one linearisation per step.
//
// The mesh is generated here: a box of pad centred on the slit, a structured grid of hexahedra each
// split into six tetrahedra along its main diagonal (Kuhn's split, conforming across cells). The slit
// is a cut: grid nodes on the slit plane strictly inside the slit (along it and above its bottom)
// are duplicated, the cells on the -normal side keep the originals and those on the +normal side use
// the copies, so the slit has two faces. The nodes on the cut's rim (its ends, its bottom edge) stay
// shared, which is what holds the two faces together at the ends. The rest shape can gape: each face
// is set back by half of `slit_opening` at the top centre, tapering to zero at the rim (elliptic
// along the slit, linear in depth); the gaping shape is stress free. Where the faces meet, a penalty
// pushes each duplicated pair apart along the slit normal, so a tight stitch closes the slit without
// the faces passing through each other.
//
// Co-rotation: each element's rotation R is taken from the polar decomposition of its deformation
// gradient F = R S, and the element force is f = -R K_e (R^T x - X) with K_e the element's linear
// stiffness, so a rigid rotation of the pad gives no elastic force (the linear model would give a
// large one). The step linearises once: (M + h C + h^2 K) v' = M v + h (f(x) + f_ext), x' = x + h v',
// with K = sum R K_e R^T (the change of R is left out, as is usual), C = alpha M + beta K, the bottom
// face fixed (its degrees of freedom are not in the system).
//
// Model / State / Workspace as in the style guide: the model is built once and const; the state
// (positions, velocities, forces for the next step, punctures) is one value; the workspace holds
// the sparse pattern, the solver and the scratch vectors, all sized at construction.
#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <Eigen/IterativeLinearSolvers>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "lapknot/physics/pad_fem_definition.hpp"
#include "lapknot/physics/thread_model.hpp"

namespace lapknot::physics {

struct PadFemModel {
  PadFemDefinition definition;
  Vec3 normal_W = Vec3::UnitX();  // slit normal (horizontal, across the slit), world frame
  Vec3 along_W = Vec3::UnitY();   // slit direction
  // Mesh.
  std::vector<Vec3> rest_position;             // [node], m
  std::vector<std::array<int, 4>> tets;        // [element] node indices, positive volume
  std::vector<uint8_t> fixed;                  // [node] 1 on the bottom face
  std::vector<double> node_mass;               // [node] kg, lumped (a quarter of each element's)
  std::vector<std::array<int, 3>> surface;     // boundary triangles, outward (slit faces included)
  // Slit: duplicated pairs (minus-side node, plus-side node), and each pair's distance along the
  // slit from its centre; the top-face pairs in order along the slit, for the gap.
  std::vector<std::array<int, 2>> slit_pairs;
  std::vector<int> top_pairs;                  // indices into slit_pairs, sorted along the slit
  std::vector<double> top_pair_along;          // m along the slit of each top pair (rest)
  double face_contact_stiffness = 0;           // N/m, resolved
  // Elements.
  std::vector<Eigen::Matrix3d> rest_shape_inverse;  // [element] inverse of [X1-X0, X2-X0, X3-X0]
  std::vector<double> volume;                       // [element] m^3
  std::vector<Eigen::Matrix<double, 12, 12>> stiffness;  // [element] linear K_e, N/m
  // Degrees of freedom: free nodes only.
  std::vector<int> dof_of_node;  // [node] first of its three rows in the system, -1 when fixed
  int dof_count = 0;
  int node_count() const { return static_cast<int>(rest_position.size()); }
  int element_count() const { return static_cast<int>(tets.size()); }
  double total_mass() const;
};

// Builds the mesh and the element matrices. Throws InputError (validate) on a bad definition.
PadFemModel make_pad_fem_model(const PadFemDefinition& definition, const std::string& source = "pad definition",
                               const std::string& field_prefix = "");

// A point embedded in an element: its position is the barycentric mix of the element's nodes, and
// a force on it goes to those nodes by the same weights.
struct PadPuncture {
  int element = -1;
  Eigen::Vector4d weights = Eigen::Vector4d::Zero();
};

enum class PadStepStatus { ok, solver_failed, non_finite };

struct PadFemState {
  std::vector<Vec3> position;        // [node] m, world
  std::vector<Vec3> velocity;        // [node] m/s
  std::vector<Vec3> external_force;  // [node] N, for the next step; cleared by it
  std::vector<PadPuncture> punctures;
  double time = 0;                   // s
  int64_t steps = 0;
  int64_t failed_steps = 0;          // a failed step keeps the positions and stops the pad
  PadStepStatus last_status = PadStepStatus::ok;

  // A puncture at `point_W`, in the element that holds it (the one it is deepest inside; a point on
  // the surface may lie outside by 1e-4 of an element in barycentric terms). Throws BugError (DEMAND)
  // when the point is not in the pad.
  int add_puncture(const PadFemModel& model, const Vec3& point_W);
  Vec3 position_of(const PadFemModel& model, int puncture) const;
  // Adds F (N) at the puncture for the next step.
  void apply_force(const PadFemModel& model, int puncture, const Vec3& force);
};

PadFemState make_pad_fem_state(const PadFemModel& model);  // at rest shape, still

// Timings of the last step's stages, seconds.
struct PadProfile {
  double rotations = 0, assemble = 0, solve = 0, integrate = 0;
};

class PadFemWorkspace {
 public:
  explicit PadFemWorkspace(const PadFemModel& model);
  PadProfile profile;
  int last_cg_iterations = 0;

 private:
  friend PadStepStatus step_pad(const PadFemModel&, PadFemState&, PadFemWorkspace&, double);
  // step_pad's stages, in the order it runs them.
  void rotate_elements(const PadFemModel& model, const PadFemState& state);
  void assemble_elements(const PadFemModel& model, const PadFemState& state, double dt);
  void assemble_slit_faces(const PadFemModel& model, const PadFemState& state, double dt);
  void assemble_inertia(const PadFemModel& model, const PadFemState& state, double dt);
  bool solve_velocities(const PadFemModel& model);
  PadStepStatus integrate(const PadFemModel& model, PadFemState& state, bool solved, double dt);
  using SparseMatrix = Eigen::SparseMatrix<double>;
  SparseMatrix system_;                               // M + h C + h^2 K over the free dofs
  std::vector<std::array<int, 48>> element_slots_;    // [element] value index of each (block, column)
  std::vector<std::array<int, 12>> pair_slots_;       // [pair] value index of aa, bb, ab, ba (x3 cols)
  std::vector<Eigen::Matrix3d> rotation_;             // [element]
  Eigen::VectorXd rhs_, velocity_, diagonal_mass_;
  std::vector<Vec3> elastic_force_;                   // [node]
  Eigen::SimplicialLDLT<SparseMatrix> ldlt_;
  Eigen::ConjugateGradient<SparseMatrix, Eigen::Lower | Eigen::Upper> cg_;
  bool pattern_analysed_ = false;
};

// One step of dt seconds. On solver failure or a non-finite result the state keeps its positions,
// its velocities go to zero, failed_steps counts it and the status says why.
PadStepStatus step_pad(const PadFemModel& model, PadFemState& state, PadFemWorkspace& workspace, double dt);

// Elastic forces (N, per node) at positions x: co-rotated, or with R = I (the linear model; for the
// tests that show why co-rotation is needed).
enum class PadRotation { corotated, linear };
void pad_elastic_forces(const PadFemModel& model, const std::vector<Vec3>& position, PadRotation rotation,
                        std::vector<Vec3>& force);

struct PadEnergy {
  double kinetic = 0, elastic = 0, face_contact = 0, gravity = 0;  // J; gravity relative to rest
  double total() const { return kinetic + elastic + face_contact + gravity; }
};
PadEnergy pad_energy(const PadFemModel& model, const PadFemState& state);

// Force the fixed base exerts on the pad (N): minus the elastic forces on the bottom nodes and
// their weight. At rest under gravity alone it is the pad's weight, upwards.
Vec3 pad_base_reaction(const PadFemModel& model, const PadFemState& state);

// Gap of the slit (mm) at the point of the slit nearest to point_W: the separation of the two faces
// along the slit normal between the duplicated top-face pairs each side of that point, interpolated
// along the slit; 0 at and beyond the slit's ends; negative while the faces press into each other.
double slit_gap_mm(const PadFemModel& model, const PadFemState& state, const Vec3& point_W);

// Rotation part of the polar decomposition F = R S (det R = +1, also for an inverted F).
Eigen::Matrix3d polar_rotation(const Eigen::Matrix3d& deformation_gradient);

}  // namespace lapknot::physics
