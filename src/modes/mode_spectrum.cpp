// The eigenmodes of a build (modes/mode_spectrum.hpp).
#include "freeform/modes/mode_spectrum.hpp"

#include <algorithm>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/eigen/arpack_shift_invert.hpp"
#include "freeform/eigen/dense_eigen.hpp"
#include "freeform/modes/eigen_clusters.hpp"

namespace freeform::modes {

double spectrum_scale(const VectorX& wh, const VectorX& wm, double length) {
  return wh.sum() / wm.sum() / (length * length);
}

Spectrum solve_mode_spectrum(const assembly::WeightSpaceMatrices& mats, const rkpm::BasisAtPoints& basis,
                             const Points& points, const VectorX& mass_weights, const SpectrumRequest& request) {
  auto log = logger();
  const long K = mats.hessian.rows();
  const bool dense = request.eigensolver == Eigensolver::Dense || (request.eigensolver == Eigensolver::Auto && K < 400);
  require(request.modes <= K - 1 || (dense && request.modes <= K),
          "modes = " + std::to_string(request.modes) + " needs more kernels than the " + std::to_string(K) +
              " in the basis; lower modes or kernel.spacing");
  const double sigma = -1e-2 * request.lambda_scale;
  const int nev = request.modes + int(std::max<long>(0, std::min<long>(6, K - 1 - request.modes)));
  Spectrum out;
  eigen::ArpackOptions options;
  options.tolerance = request.tolerance;
  out.eigen = dense ? eigen::solve_dense(mats.hessian, mats.mass, int(std::min<long>(nev, K)))
                    : eigen::solve_arpack_shift_invert(mats.hessian, mats.mass, nev, sigma, options);
  out.eigen.sigma = dense ? 0.0 : sigma;

  const long computed = out.eigen.eigenvalues.size();
  const std::vector<EigenCluster> clusters = find_eigen_clusters(out.eigen.eigenvalues, 1e-6 * request.lambda_scale);
  // the last cluster may go on past the computed eigenpairs unless every pair was computed
  const bool last_open = !clusters.empty() && clusters.back().end == computed && computed < K;
  const std::vector<EigenCluster> whole(clusters.begin(), clusters.end() - (last_open ? 1 : 0));
  const ClusterBasisReport fixed =
      fix_mode_bases(basis, points, mass_weights, whole, mats.hessian, mats.mass, out.eigen);
  auto warn = [&](std::string w) {
    log->warn("{}", w);
    out.warnings.push_back(std::move(w));
  };
  for (const EigenCluster& c : fixed.unresolved)
    warn(fmt::format("modes {} .. {} (a cluster of equal eigenvalues) are not told apart by the cluster rule: their "
                     "mix depends on the machine's rounding", c.begin, c.end - 1));
  if (fixed.rotated_clusters > 0)
    log->info("eigen: {} cluster(s) of equal eigenvalues, each basis fixed by the geometry (docs/design.md)",
              fixed.rotated_clusters);

  long m = request.modes;
  for (size_t i = 0; i < clusters.size(); ++i) {
    const EigenCluster& c = clusters[i];
    if (!(c.begin < m && c.end > m)) continue;
    const bool is_whole = !(last_open && i + 1 == clusters.size());
    if (request.complete_clusters && is_whole) {
      log->info("eigen: m = {} cuts a cluster of equal eigenvalues; extended to m = {} (complete_clusters)", m, c.end);
      m = c.end;
    } else {
      warn(fmt::format("m = {} cuts a cluster of equal eigenvalues (lambda_{} .. lambda_{} = {:.6g}): {}; the result "
                       "depends on how the loads meet the cluster's modes; set complete_clusters or another m",
                       m, c.begin, c.end - 1, out.eigen.eigenvalues(m - 1),
                       is_whole ? "the modes kept are the cluster rule's first ones, the same on every machine"
                                : "the cluster goes on past the computed modes, so the modes kept are a "
                                  "machine-dependent mix"));
    }
  }
  out.eigen.eigenvalues.conservativeResize(m);
  out.eigen.vectors.conservativeResize(Eigen::NoChange, m);
  out.eigen.residuals.conservativeResize(m);
  return out;
}

}  // namespace freeform::modes
