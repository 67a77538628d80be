#include "freeform/sim/error_estimate.hpp"

#include <cmath>

#include "freeform/core/error.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/modes/enlarged_modes.hpp"

namespace freeform::sim {

long enlarged_modes(long m, double factor, long available) {
  require(factor >= 1 && std::isfinite(factor), "estimate.modes_factor must be at least 1");
  return std::min<long>(available, long(std::ceil(factor * double(m) - 1e-9)));
}

long enlarged_modes(long m, const ErrorEstimateSettings& settings, long active_kernels, bool required) {
  // ARPACK finds fewer eigenpairs than the kernels; the build asks for six past m (mode_spectrum.hpp)
  const long available = std::max<long>(0, active_kernels - 8) + (settings.kernel_refinement > 1 ? m : 0);
  const long total = enlarged_modes(m, settings.modes_factor, available);
  require(!required || total > m, "the error estimate of m = " + std::to_string(m) +
                                      " needs a space of more modes, but the eigenproblem has " + std::to_string(active_kernels) +
                                      " kernels; use fewer modes or finer kernels (kernel.spacing)");
  return total;
}

struct StaticErrorEstimator::Impl {
  std::unique_ptr<Simulator> enlarged;
  long reduced_modes = 0;
  VectorX body_volumes;
  // the handles' weights at the quadrature points, from the mode set (evaluated there by the
  // build): the enlarged space's, and the reduced one's (its first m modes and the driven handles)
  WeightedPoints body_enlarged, body_reduced;
  double setup_seconds = 0;
};

StaticErrorEstimator::StaticErrorEstimator(const modes::ModeSet& enlarged, long reduced_modes, SimulatorOptions options,
                                           const ErrorEstimateSettings& settings)
    : impl_(std::make_unique<Impl>()) {
  Stopwatch clock;
  require(settings.tolerance > 0 && settings.tolerance < 1, "estimate.tolerance must be between 0 and 1");
  require(reduced_modes >= 1 && reduced_modes <= enlarged.basis.modes(), "the enlarged space must hold the reduced modes");
  options.use_modes = -1;
  options.is_static = true;
  // the answer of the energy itself on the full quadrature, not of a rule fitted to it. Newton
  // keeps its factorisation while it contracts fast (L-BFGS corrects it): the bend at m = 32
  // (128 modes, the file's kernels) took 7 iterations and 2 factorisations where plain Newton
  // took 4 and 4, 18 s against 29 s (a Hessian there costs 16 of the reduced space's).
  options.cubature = CubatureMethod::Full;
  options.static_keeps_factor = true;
  if (options.solver.volumetric == VolumetricMode::Auto) options.solver.volumetric = VolumetricMode::Projected;
  options.solver.tolerance = settings.tolerance;
  impl_->enlarged = std::make_unique<Simulator>(enlarged, options);
  impl_->reduced_modes = reduced_modes;
  impl_->body_volumes = enlarged.quadrature.volumes;
  const long Q = enlarged.weights.rows(), M = enlarged.weights.cols(), nd = enlarged.driven_weights.cols();
  require(Q == enlarged.quadrature.points.rows(), "the enlarged mode set has no weights at its quadrature points");
  impl_->body_enlarged.rest = impl_->body_reduced.rest = enlarged.quadrature.points;
  RowMatrixX& We = impl_->body_enlarged.weights.W;
  We.resize(Q, M + nd);
  We << enlarged.weights, enlarged.driven_weights;
  RowMatrixX& Wr = impl_->body_reduced.weights.W;
  Wr.resize(Q, reduced_modes + nd);
  Wr << enlarged.weights.leftCols(reduced_modes), enlarged.driven_weights;
  impl_->setup_seconds = clock.seconds();
}

StaticErrorEstimator::~StaticErrorEstimator() = default;
StaticErrorEstimator::StaticErrorEstimator(StaticErrorEstimator&&) noexcept = default;

Simulator& StaticErrorEstimator::enlarged() { return *impl_->enlarged; }

ErrorEstimate StaticErrorEstimator::estimate(const Simulator& reduced, double fraction, const Points& probes) {
  Impl& s = *impl_;
  Stopwatch clock;
  Simulator& big = *s.enlarged;
  const long m = reduced.modes_used(), driven = reduced.handles() - m;
  require(m == s.reduced_modes && big.handles() - big.modes_used() == driven,
          "the error estimator was made for " + std::to_string(s.reduced_modes) + " modes and " +
              std::to_string(big.handles() - big.modes_used()) + " driven handles, not " + std::to_string(m) + " and " +
              std::to_string(driven));
  // the reduced answer as a state of the enlarged space: its modes first, the extra ones at
  // zero, the driven handles last (reduced_model.hpp's layout)
  const HandleMatrix& Z = reduced.state();
  HandleMatrix Ze = HandleMatrix::Zero(3, 4 * big.handles());
  Ze.leftCols(4 * m) = Z.leftCols(4 * m);
  Ze.rightCols(4 * driven) = Z.rightCols(4 * driven);
  big.set_state(Ze, HandleMatrix::Zero(3, Ze.cols()));
  const StepReport r = big.solve_static(fraction);

  ErrorEstimate e;
  e.modes = m;
  e.enlarged_modes = big.modes_used();
  e.iterations = r.iterations;
  e.converged = r.converged;
  const double L = reduced.length();
  if (probes.rows() > 0) {
    const Points before = reduced.skin(probes).positions(Z);
    const Points after = big.skin(probes).positions(big.state());
    e.probe_error = after - before;
    e.probes = compare_positions(before, after, L);
  } else {
    e.probe_error.resize(0, 3);
  }
  e.body = compare_positions(s.body_reduced.positions(Z), s.body_enlarged.positions(big.state()), L, &s.body_volumes);
  e.seconds = clock.seconds() + s.setup_seconds;
  s.setup_seconds = 0;  // counted once
  return e;
}

StaticErrorEstimator make_error_estimator(const modes::ModeSet& file, long m, const SimulatorOptions& options,
                                          const ErrorEstimateSettings& settings) {
  const bool finer = settings.kernel_refinement > 1;
  const long total = enlarged_modes(m, settings, file.active_kernels, true);
  const modes::ModeSet more = modes::rebuild_with_modes(file, finer ? total - m : total, settings.kernel_refinement);
  return StaticErrorEstimator(modes::enlarged_mode_set(file, m, more, total), m, options, settings);
}

}  // namespace freeform::sim
