#pragma once
// Build stage: the eigenmodes Hw C = M C Lambda (METHOD.md section 4), with the shift below the
// spectrum, the choice of solver, and what a cut through a cluster of equal eigenvalues does.
//
// ARPACK's shift-invert mode needs Hw - sigma M positive definite although Hw has the constant
// null vector, so sigma sits below the spectrum at 1% of its scale, (lambda + 4 mu) / rho / L^2
// averaged over the body. Six eigenpairs past m are computed: a cluster that m cuts must be whole
// for its basis to be fixed (eigen_clusters.hpp), and complete_clusters extends m to its end.
#include <string>
#include <vector>

#include "freeform/assembly/weight_hessian.hpp"
#include "freeform/eigen/eigen_result.hpp"
#include "freeform/modes/build_settings.hpp"
#include "freeform/rkpm/rkpm_basis.hpp"

namespace freeform::modes {

struct SpectrumRequest {
  int modes = 16;                     ///< m asked for
  Eigensolver eigensolver = Eigensolver::Auto;
  double tolerance = 1e-12;           ///< ARPACK's relative tolerance
  bool complete_clusters = false;     ///< extend m to the end of a cut cluster
  double lambda_scale = 1;            ///< the spectrum's scale (1/s^2), spectrum_scale()
};

/// (sum wh / sum wm) / L^2: the scale of Hw's eigenvalues over M's, from the per-point weights
/// wh = V (lambda + 4 mu) and wm = V rho and the body's longest side L.
double spectrum_scale(const VectorX& wh, const VectorX& wm, double length);

struct Spectrum {
  eigen::EigenResult eigen;           ///< m' >= m modes, clusters fixed by the rule
  std::vector<std::string> warnings;  ///< cut clusters, rule failures
};

/// Solves for the lowest modes of `mats` (the eigenproblem's kernels at `points`, with `basis`
/// their shape functions there and `mass_weights` = V rho), fixes the clusters' bases and the
/// signs, and cuts to m (or to a cut cluster's end with complete_clusters).
Spectrum solve_mode_spectrum(const assembly::WeightSpaceMatrices& mats, const rkpm::BasisAtPoints& basis,
                             const Points& points, const VectorX& mass_weights, const SpectrumRequest& request);

}  // namespace freeform::modes
