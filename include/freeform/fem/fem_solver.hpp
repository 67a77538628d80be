#pragma once
// The full-order FEM reference (docs/fem.md): quadratic (10-node) tetrahedra with the same
// stable Neo-Hookean law as the reduced model (sim/neo_hookean.hpp), and nothing else shared
// with the code under test. Static equilibrium with load stepping (a failed load step is
// split in halves), and implicit Euler with the consistent mass matrix; both by Newton on the
// total energy with a backtracking line search, CHOLMOD for the linear systems. Held and driven
// regions are Dirichlet conditions on the nodes inside them, so a mesh with nodes on the region
// boundaries holds exactly the same material as the reduced model does.
#include <memory>
#include <string>
#include <vector>

#include "freeform/fem/tet_mesh.hpp"
#include "freeform/geometry/region.hpp"
#include "freeform/geometry/rigid_motion.hpp"
#include "freeform/material/material.hpp"

namespace freeform::fem {

struct FemOptions {
  bool is_static = true;
  double time_step = 1.0 / 60;
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();
  Eigen::Vector3d initial_velocity = Eigen::Vector3d::Zero();
  double tolerance = 1e-10;   ///< converged when the largest node move of a full Newton step < tolerance * L
  int max_iterations = 50;    ///< per (sub)step
  int max_subdivisions = 6;   ///< static: a load step that fails is split in halves up to this depth
  bool watchdog = true;       ///< a full step that raises the energy gets one more Newton step before backtracking (scene solver.watchdog)
};

struct FemStepReport {
  int iterations = 0;      ///< Newton iterations, over all sub-steps
  int factorizations = 0;
  int projected = 0;       ///< iterations that needed the PSD-projected Hessian
  int substeps = 1;
  bool converged = false;
  double energy = 0, elastic_energy = 0, kinetic_energy = 0;
  double last_move = 0;    ///< largest node move of the last Newton step (m)
  std::string message;
};

class FemSolver {
public:
  FemSolver(QuadraticTetMesh mesh, const material::Material& base,
            const std::vector<material::MaterialOverride>& overrides, const FemOptions& options);
  ~FemSolver();
  FemSolver(FemSolver&&) noexcept;

  /// Dirichlet: nodes inside `region` stay at rest. Returns how many nodes it holds.
  long add_held(const geometry::Region& region);
  /// Dirichlet: nodes inside `region` follow `motion`. Returns how many nodes it moves.
  long add_driven(const geometry::Region& region, const geometry::RigidMotion& motion);
  /// A total force (N) spread evenly over the given rest points (through the shape functions).
  void add_pull(const Points& points, const Eigen::Vector3d& force);
  /// A total force (N) spread over the material in `region` in proportion to volume.
  void add_pull(const geometry::Region& region, const Eigen::Vector3d& force);

  FemStepReport solve_static(double fraction);
  FemStepReport step();

  /// Deformed positions of rest points (each located in the rest mesh once per call).
  Points positions(const Points& rest) const;
  const QuadraticTetMesh& mesh() const;
  Points deformed_nodes() const;
  long free_dofs() const;
  double volume() const;
  double time() const;
  double elastic_energy() const;

  /// Total energy of the current load (static) or step (dynamic) at node positions X, and its
  /// gradient on the free nodes (N x 3, zero rows for held and driven nodes), for tests.
  double objective(const Points& X, Points* gradient);

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freeform::fem
