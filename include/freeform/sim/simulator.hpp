#pragma once
// Reduced-order simulation with the skinning modes of a mode file (METHOD.md section 5):
// implicit Euler as incremental-potential minimisation, or static equilibrium with load
// stepping, both by Newton with a backtracking line search on the total energy.
//
// Boundary conditions act on regions of material. When the mode file was built for a held or
// driven region (boundary-aware modes), it is satisfied exactly through the basis: held
// material has zero weights, and a driven region's handle is set to the prescribed affine map.
// Otherwise the region's quadrature points are pulled to their targets by stiff penalties
// (and the log says so).
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "freeform/core/settings_table.hpp"
#include "freeform/geometry/region.hpp"
#include "freeform/geometry/rigid_motion.hpp"
#include "freeform/modes/mode_set.hpp"
#include "freeform/sim/cubature.hpp"
#include "freeform/sim/cubature_choice.hpp"
#include "freeform/sim/fitted_cubature.hpp"
#include "freeform/sim/neo_hookean.hpp"
#include "freeform/sim/newton_solver.hpp"
#include "freeform/sim/reduced_model.hpp"
#include "freeform/sim/terms/collider_contact_term.hpp"
#include "freeform/sim/terms/ground_contact_term.hpp"

namespace freeform::sim {

using geometry::RigidMotion;

/// Increments a moving collider may take within one step (Simulator::set_collider_pose).
inline constexpr int kColliderRounds = 400;

/// The automatic Newton tolerances (SolverSettings::tolerance = 0), times the object's size L.
inline constexpr double kStaticTolerance = 1e-9, kDynamicTolerance = 1e-6;

/// The volumetric (lambda) term: projected onto the pressure space (locking-free, docs/locking.md),
/// pointwise (the plain law at each cubature point), or auto (projected when lambda > 0 and the
/// cubature is the full quadrature or fitted -- the defaults -- not with a coarsened grid).
enum class VolumetricMode { Auto, Projected, Pointwise };

struct SolverSettings {
  /// Converged when the largest point move of a Newton step < tolerance * L. 0: automatic,
  /// kStaticTolerance for static solves (accuracy runs) and kDynamicTolerance for time steps,
  /// where 1e-9 took 2.1-2.4x the Newton iterations for answers 2e-5 m apart on a 5 m beam
  /// (docs/benchmarks.md).
  double tolerance = 0;
  int max_iterations = 60;   ///< Newton iterations per time step or load step
  /// Newton iterations of a world step in which objects come near each other: an impact between
  /// objects takes more than a step alone (61 to 85 in offset collisions of two blocks in the
  /// native build, where 60 failed 3 of 15; docs/simulation.md)
  int contact_iterations = 200;
  bool reuse_hessian = true; ///< dynamics: keep the factorisation while Newton converges fast
  int quasi_newton_pairs = 8; ///< dynamics: L-BFGS pairs that correct a kept factorisation (0: plain reuse)
  bool watchdog = true;      ///< when a full Newton step raises the energy, try one more step from it before backtracking
  VolumetricMode volumetric = VolumetricMode::Auto;
  /// Degree of the pressure space (modes/pressure_space.hpp); -1: default_pressure_degree(m) --
  /// the space grows with the modes, as a mixed method's pressure must with its displacements
  /// (too small: too soft at large m; too large: locked again; docs/locking.md).
  int pressure_degree = -1;
  double penalty_factor = 1e3;  ///< penalty stiffness per point: factor * (lambda + 2 mu) V / h_q^2
};

/// Every solver setting's key ("solver.tolerance"), type, default, range and doc; the scene's
/// `solver` object is read through it (scene/scene.hpp, docs/scene.md).
const std::vector<SettingField<SolverSettings>>& solver_settings_table();

struct SimulatorOptions {
  long use_modes = -1;       ///< first m' eigenmodes of the file (-1: all)
  /// Elastic-energy cubature: fitted (NNLS, fitted_cubature.hpp), grid (the quadrature grid
  /// coarsened, cubature.hpp), full (the quadrature), or auto: fitted for dynamics, full for
  /// static solves (accuracy runs), each load step started on the mode file's fitted rule when it
  /// has a sound one for these modes (docs/simulation.md, "Static solves with a stored rule").
  CubatureMethod cubature = CubatureMethod::Auto;
  long cubature_points = 0;  ///< grid: wanted size (0: coarsened 3x per axis); fitted: at most this many (0: 40 per handle)
  CubatureFitSettings cubature_fit;
  /// static solves: keep the factorisation within a load step while Newton contracts fast,
  /// corrected by L-BFGS pairs (the error estimate's enlarged space, whose Hessian costs 16x the
  /// reduced one's; sim/error_estimate.hpp)
  bool static_keeps_factor = false;
  double time_step = 1.0 / 60;
  bool is_static = false;
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();  ///< m/s^2 in the object's rest frame
  Eigen::Vector3d initial_velocity = Eigen::Vector3d::Zero();
  SolverSettings solver;
};

class Simulator {
public:
  Simulator(const modes::ModeSet& modes, const SimulatorOptions& options);
  ~Simulator();
  Simulator(Simulator&&) noexcept;

  /// Hold the material in `region` at rest. Returns true when the basis does it exactly.
  bool add_held(const geometry::Region& region);
  /// Move the material in `region` rigidly. Returns the id for set_driven_target and whether
  /// the basis represents it exactly (a driven handle of the mode file).
  std::pair<int, bool> add_driven(const geometry::Region& region, const RigidMotion& motion);
  /// Replace a driven region's motion by an explicit target x = R X + t from now on (engines:
  /// a robot gripper, set every frame).
  void set_driven_target(int id, const Eigen::Matrix3d& R, const Eigen::Vector3d& t);
  /// A total force (N) spread evenly over the given rest points.
  void add_pull(const Points& points, const Eigen::Vector3d& force);
  /// A total force (N) spread over the quadrature points in `region`.
  void add_pull(const geometry::Region& region, const Eigen::Vector3d& force);
  /// Ground plane {x : n . x >= c} in contact with `samples` (rest points of the surface), by a
  /// barrier no sample crosses and Coulomb friction (terms/ground_contact_term.hpp). Zero settings
  /// are automatic: distance 1e-3 L, a stiffness at which a tenth of the samples carry the weight
  /// at half that distance, slip velocity 1e-5 L/s.
  /// Throws when a sample starts at or below the plane.
  void set_ground(GroundContact contact, const Points& samples);
  /// The same, frictionless, with the given stiffness (0: automatic).
  void set_ground(const Eigen::Vector3d& normal, double offset, const Points& samples, double stiffness = 0);
  /// The total force of the ground on the object at the current state (N, object frame).
  Eigen::Vector3d ground_force() const;
  /// The smallest gap between the ground's samples and the plane (m; infinity without ground).
  double ground_gap() const;

  /// A rigid collider: `mesh` (triangles in its own frame, open or closed) placed by `pose` in
  /// the object's frame, in contact with `samples` (rest points of the surface) by a barrier no
  /// sample crosses and Coulomb friction (terms/collider_contact_term.hpp). Zero settings are
  /// automatic as for the ground. Throws, naming `name`, when a sample starts on or inside it.
  /// Returns the id for set_collider_pose.
  int add_collider(const geometry::TriangleMesh& mesh, ColliderContact contact, const Points& samples,
                   const Eigen::Isometry3d& pose = Eigen::Isometry3d::Identity(), const std::string& name = "collider");
  /// The pose collider `id` reaches at the end of the next step (or load step). It moves there in
  /// increments that keep every gap above a tenth of itself, the object answering each one; a
  /// collider that cannot get there (the object is pinned against it) fails the step, saying so.
  void set_collider_pose(int id, const Eigen::Isometry3d& pose);
  const Eigen::Isometry3d& collider_pose(int id) const;
  /// The total force of collider `id` on the object at the current state (N, object frame).
  Eigen::Vector3d collider_force(int id) const;
  /// The smallest distance of the samples to collider `id` (m).
  double collider_gap(int id) const;
  long colliders() const;

  /// Forces (N, one row per point) at skinned points (from skin()) that act from now on until
  /// set again; no forces (zero rows) removes them. For forces an engine computes every frame (its own
  /// contact, wind, a user's drag): they enter the objective as the potential -sum_i f_i . x_i(Z),
  /// constant over the step (explicit in the force, implicit in everything else).
  void set_point_forces(const SkinnedPoints& points, const Points& forces);
  /// An engine's own energy over the handles, added to the objective at every evaluation: the
  /// function returns E(Z) and, when asked, adds dE/dZ (3 x 4n) into *gradient and d^2E/dz^2
  /// (12n x 12n, the layout of objective()) into *hessian. It is called once per evaluation
  /// (not per point), and its Hessian should be positive semi-definite for Newton's factorisation.
  using EnergyTerm = std::function<double(const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian)>;
  void add_energy_term(EnergyTerm term);

  /// One implicit Euler step of size options.time_step.
  StepReport step();
  /// Static equilibrium at load fraction `fraction` (gravity, pulls and driven motions scaled).
  StepReport solve_static(double fraction);

  double time() const;
  long handles() const;       ///< n = m' + driven handles of the file
  long modes_used() const;    ///< m'
  const HandleMatrix& state() const;  ///< Z, 3 x 4n
  const HandleMatrix& velocity() const;  ///< dZ/dt, 3 x 4n
  void set_state(const HandleMatrix& Z, const HandleMatrix& velocity);
  /// The handle weights (and gradients) of this simulator's handles at arbitrary rest points;
  /// points beyond the kernels' reach take their nearest quadrature point's (with a warning).
  modes::HandleWeights handle_weights(const Points& rest, bool with_gradients = false) const;
  /// The linear maps of arbitrary rest points for this simulator's handles.
  SkinnedPoints skin(const Points& rest, bool with_gradients = false) const;
  const Cubature& cubature() const;
  /// Static solves with cubature "auto": the points of the mode file's fitted rule that each
  /// load step starts with before it finishes on the full quadrature (0: not used).
  long static_start_points() const;
  /// How the fitted cubature came out (points == 0 when the rule is not fitted).
  const CubatureFitReport& cubature_report() const;
  /// Energies of the current state (elastic at the cubature, kinetic with the reduced mass).
  double elastic_energy() const;
  double kinetic_energy() const;
  /// The reduced mass matrix M_A (4n x 4n; M_z = I_3 (x) M_A).
  const MatrixX& reduced_mass() const;
  /// Total energy, gradient (3 x 4n) and optionally Hessian of the current objective at Z, for tests.
  double objective(const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian, bool project = false);
  std::vector<std::string> notes() const;  ///< what fell back to penalties, and similar

  double mass() const;    ///< kg, over the quadrature
  double length() const;  ///< L, the object's size (m)
  const SimulatorOptions& options() const;

  // ----- one time step in stages, for a World (sim/world.hpp) that solves several objects'
  // steps in one Newton solve; step() is these stages with this object alone -----
  /// Starts a step: the inertial prediction, the contacts' friction lagged, the warm start
  /// (the last step's end when the path to the prediction crosses a contact).
  void begin_step();
  /// One increment of every collider toward its pose for the step (round `round` of at most
  /// kColliderRounds); true when all have reached it. `carry`: a collider striking a free body
  /// may start it carried along (only when nothing else constrains the body).
  bool move_colliders(int round, bool carry);
  /// The objective of the step begun (driven handles placed in step_state() first), and the
  /// Newton tolerance (m) the solver settings ask for.
  NewtonObjective step_objective();
  double step_tolerance() const;
  /// The state Newton works on during a step (the step's start until the solve moves it).
  HandleMatrix& step_state();
  /// Ends the step: velocity from the state reached, and the report's kinetic and elastic energy.
  StepReport end_step(StepReport report);

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freeform::sim

template <>
struct freeform::OptionNames<freeform::sim::VolumetricMode> {
  using E = sim::VolumetricMode;
  static constexpr std::array<std::pair<E, const char*>, 3> names{
      {{E::Auto, "auto"}, {E::Projected, "projected"}, {E::Pointwise, "pointwise"}}};
};
