#pragma once
// Newton's method on the reduced objective over the handles Z (3 x 4n), for implicit Euler
// steps and static load steps alike (METHOD.md section 5): a Cholesky factorisation of the
// Hessian (by blocks where several objects are solved together, eigen/block_cholesky.hpp;
// projected to positive semi-definite point by point when the exact one is not positive
// definite), a backtracking line search with Armijo's condition on the objective, a
// watchdog step when a full step raises it, and, when asked to reuse the factorisation
// across calls, L-BFGS pairs that correct it (Nocedal and Wright, algorithm 7.4, with H0 the
// kept Hessian). Converged when a step moves no point by more than the tolerance.
//
// The solver knows the objective only through NewtonObjective: one call per evaluation of the
// whole objective, never per point.
#include <functional>
#include <string>
#include <vector>

#include "freeform/eigen/block_cholesky.hpp"
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim {

/// What one time step or load step did.
struct StepReport {
  int iterations = 0;
  int factorizations = 0;
  int watchdog_steps = 0, watchdog_accepted = 0;  ///< watchdog steps tried and kept (newton_solver.cpp)
  bool converged = false;
  double gradient_norm = 0, initial_gradient_norm = 0;
  double energy = 0;          ///< total incremental potential at the end
  double elastic_energy = 0;  ///< J, at the end (to second order in the Newton tolerance: simulator.cpp)
  double kinetic_energy = 0;  ///< J
  std::string message;        ///< why it did not converge, with a hint
  std::vector<double> energy_history;  ///< total energy after each Newton iteration
};

/// "Newton did not converge in `iterations` iterations (gradient norm ... from ...)", with the
/// hint naming `budget_setting`, the setting that gave those iterations.
std::string not_converged_message(int iterations, double gradient_norm, double initial_gradient_norm,
                                  const char* budget_setting = "solver.max_iterations");

/// Adds the report of one round of a step (a solve after a collider increment) to the step's:
/// counts summed, the last round's state and energies, the first round's initial gradient.
void add_round(StepReport& total, const StepReport& round, bool first);

/// Which Hessian Newton asks the objective for.
struct HessianRequest {
  bool project = false;  ///< projected per point to positive semi-definite
  /// a cheaper model of it may be given (a static solve's fitted rule); false once Newton has
  /// seen the model contract slowly
  bool model = false;
  /// friction's curvature from its quadratic upper bound (contact::slip_potential), asked for
  /// after a backtracked step in a step with friction (newton_solver.cpp)
  bool friction_bound = false;
};

/// The objective as Newton sees it.
struct NewtonObjective {
  /// E(Z); with `gradient` (3 x 4n, sized by the caller), dE/dZ written into it.
  std::function<double(const HandleMatrix& Z, HandleMatrix* gradient)> value;
  /// d^2E/dz^2 over the coordinates r * 4n + c of Z(r, c) (12n x 12n, block (r, r') = d^2 E /
  /// dZ_r dZ_r') written into `hessian`: one dense block for one object (make_dense), or a block
  /// per object and coupling blocks where objects touch (a world), as `request` asks.
  std::function<void(const HandleMatrix& Z, eigen::BlockSparseMatrix& hessian, const HessianRequest& request)> hessian;
  /// The largest displacement (m) of the object's points under a change `step` of Z.
  std::function<double(const HandleMatrix& step)> largest_move;
  /// The largest fraction (<= 1) of a step D from Z that the objective admits (continuous
  /// collision detection of a contact term); empty: 1. The line search starts there.
  std::function<double(const HandleMatrix& Z, const HandleMatrix& D)> max_step;
  /// The step starts on the ground (a sample within its dhat) or with objects near each other.
  /// Newton then takes no watchdog step: a full step that raises the energy there mostly rose
  /// against a barrier, and the watchdog's Hessian at that trial point is one more
  /// factorisation per iteration that saves none (docs/simulation.md, "Watchdog step").
  bool in_contact = false;
  /// Some contact has friction in this step (its normal force lagged at the step's start).
  bool friction = false;
  /// Coordinates (index r * 4n + c of Z(r, c)) that stay where they are: held or driven handles.
  std::vector<char> fixed;
  /// Called with every state Newton moves to (each iteration's and the converged answer's);
  /// empty: nothing. For checks and viewers: it must not change what the objective returns.
  std::function<void(const HandleMatrix& Z)> moved;
};

struct NewtonSettings {
  int max_iterations = 60;     ///< per call
  int quasi_newton_pairs = 8;  ///< L-BFGS pairs on a kept factorisation (0: plain reuse)
  bool watchdog = true;        ///< one more step from a full step that raised the energy before backtracking
};

class NewtonSolver {
public:
  explicit NewtonSolver(const NewtonSettings& settings = {}) : settings_(settings) {}

  /// Minimises `f` from Z until a step moves no point more than `tolerance` (m). `reuse`: keep
  /// the factorisation from the last call, and this call's first one, while Newton contracts
  /// fast (refactoring when it does not). `iterations`: this call's budget (0: the settings').
  StepReport minimise(const NewtonObjective& f, HandleMatrix& Z, double tolerance, bool reuse, int iterations = 0);
  const NewtonSettings& settings() const { return settings_; }

  /// Drops the kept factorisation (the objective's Hessian changed: a term added, say).
  void forget_factor() { have_factor_ = false; }
  /// Drops the L-BFGS pairs.
  void clear_pairs();

private:
  bool refactor(const NewtonObjective& f, const HandleMatrix& Z, StepReport& report);
  VectorX inverse_hessian_times(VectorX q) const;
  void remember_step(const HandleMatrix& step, const HandleMatrix& gradient_change);
  bool watchdog(const NewtonObjective& f, const HandleMatrix& Z, const HandleMatrix& D, HandleMatrix G_trial,
                double bound, StepReport& report, HandleMatrix& Z_out, double& E_out, HandleMatrix& G_out);

  NewtonSettings settings_;
  eigen::BlockCholesky factor_;
  bool have_factor_ = false;
  bool model_hessian_ = true;  // the objective's Hessian model is still in use this call
  bool friction_bound_ = false;  // the next factorisation takes friction's upper bound (HessianRequest)
  bool factor_bounded_ = false;  // the kept factorisation took it
  std::vector<VectorX> qn_s_, qn_y_;  // L-BFGS pairs since the factorisation, oldest first
  std::vector<double> qn_rho_;
};

}  // namespace freeform::sim
