// The solver settings' table (include/freeform/sim/simulator.hpp): what each Newton setting is
// called in a scene, what it may be and what it means (docs/scene.md).
#include "freeform/sim/simulator.hpp"

namespace freeform::sim {

const std::vector<SettingField<SolverSettings>>& solver_settings_table() {
  using S = SolverSettings;
  static const std::vector<SettingField<S>> table = {
      setting<S>("solver.tolerance", "", [](S& s) -> auto& { return s.tolerance; }, "0", at_least(0),
                 "Newton stops when the largest move of a cubature point in a step is below tolerance x L; 0 = automatic: "
                 "1e-6 for time steps, 1e-9 for static solves (docs/benchmarks.md)"),
      setting<S>("solver.max_iterations", "", [](S& s) -> auto& { return s.max_iterations; }, "60", at_least(1),
                 "per time step or load step; not converging is an error in the log, the frame's `converged` flag, and exit code 1"),
      setting<S>("solver.contact_iterations", "", [](S& s) -> auto& { return s.contact_iterations; }, "200", at_least(1),
                 "Newton iterations of a step in which objects come near each other (an impact between objects takes more than "
                 "a step alone; docs/simulation.md)"),
      setting<S>("solver.reuse_hessian", "", [](S& s) -> auto& { return s.reuse_hessian; }, "true", any_value(),
                 "dynamics: keep the Hessian factorisation across iterations and steps while Newton contracts (gradient ratio < 0.5, full steps)"),
      setting<S>("solver.watchdog", "", [](S& s) -> auto& { return s.watchdog; }, "true", any_value(),
                 "when a full Newton step raises the energy, try one more Newton step from it before backtracking, and keep both if "
                 "they land below the Armijo bound (docs/robustness.md); not in steps that start on the ground or with objects near "
                 "each other (docs/simulation.md); ffsim and the FEM reference (ffref, ffcompare) both read it"),
      setting<S>("solver.quasi_newton_pairs", "", [](S& s) -> auto& { return s.quasi_newton_pairs; }, "8", between(0, 100),
                 "dynamics: L-BFGS pairs that correct the kept factorisation (0: plain reuse; docs/simulation.md)"),
      setting<S>("solver.penalty_factor", "", [](S& s) -> auto& { return s.penalty_factor; }, "1000", positive(),
                 "penalty stiffness per point = factor (lambda + 2 mu) V_q / h_q^2"),
      setting<S>("solver.volumetric", "", [](S& s) -> auto& { return s.volumetric; }, "auto", any_value(),
                 "`projected`: the lambda part of the energy on the pressure space (locking-free, docs/locking.md); `pointwise`: the "
                 "plain law; `auto`: projected with the full quadrature or a fitted cubature (the defaults), pointwise with a coarsened grid"),
      setting<S>("solver.pressure_degree", "", [](S& s) -> auto& { return s.pressure_degree; }, "-1", between(-1, 6),
                 "degree of the pressure space; -1: 1 below m = 8, then the smallest d with m <= 2 x 4^d (8-32: 2, 33-128: 3; docs/locking.md)"),
  };
  return table;
}

}  // namespace freeform::sim
