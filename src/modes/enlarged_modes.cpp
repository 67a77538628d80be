#include "freeform/modes/enlarged_modes.hpp"

#include <cmath>
#include <filesystem>
#include <memory>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/modes/build_modes.hpp"

namespace freeform::modes {

namespace {
/// The rebuild's stage lines left out (ffsim's log says what the estimate did, once); its
/// warnings stay, numerical trouble in the enlarged space is said.
struct QuietLog {
  spdlog::level::level_enum before = logger()->level();
  QuietLog() { logger()->set_level(std::max(before, spdlog::level::warn)); }
  ~QuietLog() { logger()->set_level(before); }
};
}  // namespace

void require_rebuildable(const ModeSet& file) {
  const std::string& input = file.settings.input;
  require(is_primitive(input) || std::filesystem::exists(input),
          "the error estimate rebuilds the modes from the mode file's input '" + input +
              "', which is not found; run ffsim where ffbuild ran, or rebuild the mode file");
}

ModeSet rebuild_with_modes(const ModeSet& file, long modes, double refinement) {
  require(modes >= 1, "the enlarged space needs at least one mode");
  require(refinement >= 1 && std::isfinite(refinement), "estimate.kernel_refinement must be at least 1");
  BuildSettings settings = file.settings;
  settings.modes = int(modes);
  settings.fit_cubature = false;
  settings.complete_clusters = false;
  settings.kernel_spacing = file.settings.kernel_spacing / refinement;  // h_q and the blend width stay: the same quadrature
  const std::string& input = settings.input;
  require_rebuildable(file);
  ModeSet more;
  {
    QuietLog quiet;
    more = build_modes(settings);
  }
  require(more.input_hash == file.input_hash,
          "the error estimate rebuilds the modes from '" + input + "', which changed since the mode file was built; rebuild it");
  const bool same_points = more.quadrature.points.rows() == file.quadrature.points.rows() &&
                           (more.quadrature.points - file.quadrature.points).cwiseAbs().maxCoeff() == 0.0;
  require(same_points && (refinement > 1 || more.basis.kernels.size() == file.basis.kernels.size()),
          "the error estimate's rebuild from '" + input + "' gives " + std::to_string(more.quadrature.points.rows()) +
              " quadrature points and " + std::to_string(more.basis.kernels.size()) + " kernels where the mode file has " +
              std::to_string(file.quadrature.points.rows()) + " and " + std::to_string(file.basis.kernels.size()) +
              " (a file of another FreeForm version?); rebuild the mode file");
  return more;
}

ModeSet enlarged_mode_set(const ModeSet& file, long m, const ModeSet& more, long total) {
  require(m >= 1 && m <= file.basis.modes(), "the reduced space's m must be between 1 and the file's modes");
  require(more.weights.rows() == file.weights.rows(), "the enlarged space's rebuild has another quadrature");
  const bool same_kernels = more.basis.kernels.size() == file.basis.kernels.size() &&
                            (more.basis.kernels.centres() - file.basis.kernels.centres()).cwiseAbs().maxCoeff() == 0.0;
  const long first = same_kernels ? m : 0, extra = total - m;  // the columns of `more` that follow
  require(extra >= 0 && first + extra <= more.basis.modes(), "the enlarged space asks for more modes than its rebuild has");
  ModeSet out = file;
  out.basis.coefficients = file.basis.coefficients.leftCols(m);
  if (same_kernels) {
    out.basis.coefficients.conservativeResize(Eigen::NoChange, total);
    out.basis.coefficients.rightCols(extra) = more.basis.coefficients.middleCols(first, extra);
  } else {
    auto finer = std::make_shared<SkinningBasis>(more.basis);
    finer->coefficients = more.basis.coefficients.leftCols(extra);
    finer->driven_coefficients.resize(finer->coefficients.rows(), 0);
    // no driven handles of its own (the file's are the space's); its modes vanish on the driven
    // regions as on the held ones, through the blend the regions give
    out.basis.appended = finer;
  }
  out.weights.resize(file.weights.rows(), total);
  out.weights.leftCols(m) = file.weights.leftCols(m);
  out.weights.rightCols(extra) = more.weights.middleCols(first, extra);
  out.eigen.eigenvalues.resize(total);
  out.eigen.eigenvalues.head(m) = file.eigen.eigenvalues.head(m);
  out.eigen.eigenvalues.tail(extra) = more.eigen.eigenvalues.segment(first, extra);
  if (more.eigen.residuals.size() >= first + extra && file.eigen.residuals.size() >= m) {
    out.eigen.residuals.resize(total);
    out.eigen.residuals.head(m) = file.eigen.residuals.head(m);
    out.eigen.residuals.tail(extra) = more.eigen.residuals.segment(first, extra);
  }
  out.eigen.vectors.resize(0, 0);  // the coefficients are of two kernel sets when finer
  out.cubature = StoredCubature{};
  out.pressure = with_degree(file.pressure.empty() ? pressure_frame(file.quadrature.points, file.quadrature.volumes) : file.pressure,
                             default_pressure_degree(total));
  return out;
}

}  // namespace freeform::modes
