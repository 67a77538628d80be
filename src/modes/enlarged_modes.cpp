#include "freeform/modes/enlarged_modes.hpp"

#include <filesystem>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/modes/build_modes.hpp"

namespace freeform::modes {

namespace {
/// The rebuild's stage lines and warnings (a cut cluster at the enlarged space's end, known from
/// the file's own build) left out: ffsim's log says what the estimate did, once.
struct QuietLog {
  spdlog::level::level_enum before = logger()->level();
  QuietLog() { logger()->set_level(std::max(before, spdlog::level::err)); }
  ~QuietLog() { logger()->set_level(before); }
};
}  // namespace

ModeSet rebuild_with_modes(const ModeSet& file, long modes) {
  require(modes >= 1, "the enlarged space needs at least one mode");
  BuildSettings settings = file.settings;
  settings.modes = int(modes);
  settings.fit_cubature = false;
  settings.complete_clusters = false;
  const std::string& input = settings.input;
  require(is_primitive(input) || std::filesystem::exists(input),
          "the error estimate rebuilds the modes from the mode file's input '" + input +
              "', which is not found; run ffsim where ffbuild ran, or rebuild the mode file");
  ModeSet more;
  {
    QuietLog quiet;
    more = build_modes(settings);
  }
  require(more.input_hash == file.input_hash,
          "the error estimate rebuilds the modes from '" + input + "', which changed since the mode file was built; rebuild it");
  require(more.quadrature.points.rows() == file.quadrature.points.rows() &&
              more.basis.kernels.size() == file.basis.kernels.size(),
          "the error estimate's rebuild from '" + input + "' gives " + std::to_string(more.quadrature.points.rows()) +
              " quadrature points and " + std::to_string(more.basis.kernels.size()) + " kernels where the mode file has " +
              std::to_string(file.quadrature.points.rows()) + " and " + std::to_string(file.basis.kernels.size()) +
              " (a file of another FreeForm version?); rebuild the mode file");
  return more;
}

ModeSet enlarged_mode_set(const ModeSet& file, long m, const ModeSet& more, long total) {
  require(m >= 1 && m <= file.basis.modes(), "the reduced space's m must be between 1 and the file's modes");
  require(total >= m && total <= more.basis.modes(), "the enlarged space asks for more modes than its rebuild has");
  ModeSet out = file;
  const long K = file.basis.coefficients.rows();
  out.basis.coefficients.resize(K, total);
  out.basis.coefficients.leftCols(m) = file.basis.coefficients.leftCols(m);
  out.basis.coefficients.rightCols(total - m) = more.basis.coefficients.middleCols(m, total - m);
  out.weights.resize(file.weights.rows(), total);
  out.weights.leftCols(m) = file.weights.leftCols(m);
  out.weights.rightCols(total - m) = more.weights.middleCols(m, total - m);
  out.eigen.eigenvalues.resize(total);
  out.eigen.eigenvalues.head(m) = file.eigen.eigenvalues.head(m);
  out.eigen.eigenvalues.tail(total - m) = more.eigen.eigenvalues.segment(m, total - m);
  if (more.eigen.residuals.size() >= total && file.eigen.residuals.size() >= m) {
    out.eigen.residuals.resize(total);
    out.eigen.residuals.head(m) = file.eigen.residuals.head(m);
    out.eigen.residuals.tail(total - m) = more.eigen.residuals.segment(m, total - m);
  }
  out.eigen.vectors = out.basis.coefficients;
  out.cubature = StoredCubature{};
  out.pressure = with_degree(file.pressure.empty() ? pressure_frame(file.quadrature.points, file.quadrature.volumes) : file.pressure,
                             default_pressure_degree(total));
  return out;
}

}  // namespace freeform::modes
