#pragma once
// An a-posteriori estimate of a static answer's error (docs/accuracy.md, "Error estimates").
//
// Every mode is a combination of RKPM kernels, so the reduced space of m modes sits inside a
// larger space of the same kind (modes/enlarged_modes.hpp): by default the file's m modes
// followed by 3m modes of the same build on kernels twice as fine over the same quadrature, so
// it holds both more modes and a finer kernel spacing. The estimator starts that space's Newton
// from the reduced answer (the extra handles at zero) with the same loads, boundary conditions
// and law, on the full quadrature, and takes the difference of the two answers' positions as the
// reduced answer's error. What the larger space shares with the reduced one (the quadrature, a
// penalty) is not in it, and the saturation it rests on (the larger space's error well below the
// reduced one's) is measured in docs/accuracy.md.
#include <memory>

#include "freeform/modes/mode_set.hpp"
#include "freeform/sim/error_metrics.hpp"
#include "freeform/sim/simulator.hpp"

namespace freeform::sim {

struct ErrorEstimateSettings {
  double modes_factor = 4;    ///< the enlarged space has ceil(factor m) modes (at most the kernels)
  /// > 1: the modes beyond the reduced ones come from kernels this much finer (on the same
  /// quadrature), so the estimate also sees the kernel spacing's error; 1: the same kernels
  double kernel_refinement = 2;
  /// the enlarged space's Newton stops when a step moves no point more than this times L: a
  /// hundredth of the smallest errors the beam table estimates (normalized max 5e-4)
  double tolerance = 5e-6;
};

struct ErrorEstimate {
  long modes = 0, enlarged_modes = 0;
  ErrorMetrics probes;  ///< at the probe points given (points 0 without)
  ErrorMetrics body;    ///< over the quadrature points, each weighted by its volume
  Points probe_error;   ///< P x 3: x_enlarged - x_reduced at the probes (object frame)
  int iterations = 0;   ///< the enlarged space's Newton iterations
  bool converged = false;  ///< whether they reached the static tolerance (else the estimate is their last iterate)
  double seconds = 0;   ///< the estimate's cost: the enlarged simulator's set-up and Newton
};

/// The number of modes the enlarged space of an m-mode answer has: ceil(factor m), at most
/// `available` (the kernels of the eigenproblem).
long enlarged_modes(long m, double factor, long available);
/// The same for a file whose eigenproblem has `active_kernels` kernels and the estimate's
/// settings: ARPACK's margin below the kernels, and with finer kernels the file's m on top.
/// With `required`, throws freeform::Error saying what to change when that is not above m.
long enlarged_modes(long m, const ErrorEstimateSettings& settings, long active_kernels, bool required);

class StaticErrorEstimator {
public:
  /// `enlarged`: modes::enlarged_mode_set for `reduced_modes` modes; `options`: the reduced
  /// simulator's (the estimator makes them static on the full quadrature, Newton keeping its
  /// factorisation, with the locking-free term wherever the law has lambda > 0).
  StaticErrorEstimator(const modes::ModeSet& enlarged, long reduced_modes, SimulatorOptions options,
                       const ErrorEstimateSettings& settings);
  ~StaticErrorEstimator();
  StaticErrorEstimator(StaticErrorEstimator&&) noexcept;

  /// The enlarged space's simulator: give it the reduced simulator's held and driven regions and pulls.
  Simulator& enlarged();
  /// The error of `reduced`'s current answer at load fraction `fraction`, at `probes` (rest
  /// points, object frame) and over the body.
  ErrorEstimate estimate(const Simulator& reduced, double fraction, const Points& probes);

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The estimator of an m-mode answer of `file`'s modes, its enlarged space of
/// enlarged_modes(m, settings.modes_factor) modes rebuilt from the file's input at
/// settings.kernel_refinement (modes/enlarged_modes.hpp; throws when the input is missing or changed).
StaticErrorEstimator make_error_estimator(const modes::ModeSet& file, long m, const SimulatorOptions& options,
                                          const ErrorEstimateSettings& settings = {});

}  // namespace freeform::sim
