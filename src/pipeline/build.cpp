// The whole build as one call (pipeline/build.hpp).
#include "freeform/pipeline/build.hpp"

#include "freeform/core/log.hpp"
#include "freeform/sim/fitted_cubature.hpp"

namespace freeform::pipeline {

modes::ModeSet build(const modes::BuildSettings& settings) {
  if (!settings.fit_cubature) return modes::build_modes(settings);
  modes::HandleWeights at_quadrature;  // the fit integrates over the quadrature the build has the basis at
  modes::ModeSet ms = modes::build_modes(settings, &at_quadrature);
  // the dynamics cubature for these modes, once here instead of at every simulator start
  auto log = logger();
  const sim::CubatureFitReport report = sim::store_fitted_cubature(ms, &at_quadrature);
  ms.timings.emplace_back("cubature", report.seconds);
  if (report.full_quadrature)
    log->info("cubature: a fitted rule would keep over a quarter of the quadrature; stored the quadrature itself "
              "({:.2f} s)", report.seconds);
  else
    log->info("cubature: {} points fitted for the {} modes (force residual {:.2e}, validation {:.2e}) in {:.2f} s",
              report.points, ms.basis.modes(), report.training_residual, report.validation_residual, report.seconds);
  const std::string note = sim::cubature_fit_warning(report, ms.cubature.tolerance);
  if (!note.empty()) {
    log->warn("{}", note);
    ms.warnings.push_back(note);
  }
  return ms;
}

}  // namespace freeform::pipeline
