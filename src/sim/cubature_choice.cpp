// Definitions behind sim/cubature_choice.hpp.
#include "freeform/sim/cubature_choice.hpp"

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"

namespace freeform::sim {

namespace {
/// The fitted rule a mode file stores (/cubature) as a cubature over its quadrature points.
Cubature stored_fitted_rule(const modes::ModeSet& ms) {
  Cubature c;
  c.coarsening = 0;
  c.fitted = true;
  c.source = ms.cubature.source;
  c.weights = ms.cubature.weights;
  c.positions.resize(long(c.source.size()), 3);
  for (size_t i = 0; i < c.source.size(); ++i) c.positions.row(long(i)) = ms.quadrature.points.row(c.source[i]);
  return c;
}
}  // namespace

CubatureChoice choose_cubature(const modes::ModeSet& ms, long m, const std::vector<NeoHookean>& quad_material,
                               const CubatureRequest& request) {
  using M = CubatureMethod;
  const M method = request.method;
  require(request.points >= 0, "cubature_points must be >= 0");
  const Points& quad_points = ms.quadrature.points;
  const VectorX& quad_volumes = ms.quadrature.volumes;
  const double length = ms.bounding_length > 0 ? ms.bounding_length : 1.0;
  const double quad_spacing = ms.settings.quad_spacing > 0 ? ms.settings.quad_spacing : length / 80;
  const double grid_spacing = ms.quadrature.spacing > 0 ? ms.quadrature.spacing : quad_spacing;

  CubatureChoice out;
  // a size covering the quadrature is the quadrature; static solves default to it (accuracy runs)
  M chosen = method != M::Auto ? method : request.is_static ? (request.points > 0 ? M::Grid : M::Full) : M::Fitted;
  if (request.points >= quad_points.rows()) chosen = M::Full;
  CubatureFitSettings fs = request.fit;
  if (request.points > 0) fs.max_points = request.points;
  CubatureFitSettings stored_settings;
  stored_settings.tolerance = ms.cubature.tolerance;
  const bool stored_rule_fits = !ms.cubature.empty() && ms.cubature.modes == m && fs == stored_settings;
  CubatureFitReport& report = out.report;
  if (chosen == M::Fitted && stored_rule_fits) {
    // the rule ffbuild fitted for exactly these modes and settings
    out.rule = stored_fitted_rule(ms);
    report.points = out.rule.size();
    report.training_residual = ms.cubature.training_residual;
    report.validation_residual = ms.cubature.validation_residual;
    report.from_mode_file = true;
    logger()->info("fitted cubature from the mode file: {} points, force residual {:.2e} (validation {:.2e})",
                   out.rule.size(), ms.cubature.training_residual, ms.cubature.validation_residual);
  } else if (chosen == M::Fitted) {
    out.rule = fit_cubature(quad_points, quad_volumes, ms.materials.density, quad_material, ms.basis, m, length, fs, &report);
    if (report.full_quadrature)
      logger()->info("cubature: a fitted rule would keep over a quarter of the {} quadrature points; the quadrature is used",
                     out.rule.size());
    else
      logger()->info("fitted cubature: {} points from {} candidates, {} training poses, force residual {:.2e} "
                     "(validation {:.2e}), {:.2f} s",
                     report.points, report.candidates, report.poses, report.training_residual, report.validation_residual,
                     report.seconds);
  } else {
    const long wanted = chosen == M::Full ? quad_points.rows() : request.points;
    out.rule = select_cubature(quad_points, quad_volumes, grid_spacing, wanted);
  }
  // the stored rule and a fresh fit alike: a poor rule is said, not hidden. One that misses over a
  // fifth of the forces is broken (a stagnated fit: 0.87 moved a cloud's handles 20x too far;
  // the worst kept rule of the input table, 0.06, is only warned about), and the automatic choice
  // takes the quadrature itself instead (exact, slower); "fitted" keeps it as asked
  if (chosen == M::Fitted) {
    std::string note = cubature_fit_warning(report, fs.tolerance);
    const double broken = 0.2;
    if (!note.empty() && method == M::Auto && report.validation_residual > broken) {
      out.rule = select_cubature(quad_points, quad_volumes, grid_spacing, quad_points.rows());
      report.points = out.rule.size();
      report.full_quadrature = true;
      note += "; cubature auto uses the full quadrature instead (" + std::to_string(out.rule.size()) + " points)";
    }
    if (!note.empty()) {
      out.notes.push_back(note);
      logger()->warn("{}", note);
    }
  }
  // a static solve on the full quadrature starts from the stored rule's answer when the file has
  // a sound rule for these modes
  CubatureFitReport stored_report;
  stored_report.points = long(ms.cubature.source.size());
  stored_report.training_residual = ms.cubature.training_residual;
  stored_report.validation_residual = ms.cubature.validation_residual;
  if (request.is_static && method == M::Auto && chosen == M::Full && stored_rule_fits &&
      cubature_fit_warning(stored_report, ms.cubature.tolerance).empty())
    out.static_start = stored_fitted_rule(ms);
  return out;
}

}  // namespace freeform::sim
