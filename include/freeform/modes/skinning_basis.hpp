#pragma once
// Skinning weights as functions of the rest position: W_j(X) = s(X) sum_k Psi_k(X) C_kj for
// the eigenmodes, and b_r(X) + s(X) sum_k Psi_k(X) D_kr for driven handles
// (METHOD.md section 4, boundary_blend.hpp). This is what /basis of a mode file holds, so
// weights and their gradients can be evaluated anywhere: quadrature points, mesh vertices,
// splat centres, probe points.
#include <tbb/parallel_for.h>

#include "freeform/core/types.hpp"
#include "freeform/modes/boundary_blend.hpp"
#include "freeform/rkpm/rkpm_basis.hpp"

namespace freeform::modes {

/// Multiplies every shape function by the blend s(X): values s Psi, gradients s grad Psi + Psi grad s.
inline void apply_blend(const BoundaryRegions& regions, const Points& points, rkpm::BasisAtPoints& basis) {
  if (regions.empty()) return;
  tbb::parallel_for(0L, basis.rows, [&](long p) {
    Eigen::Vector3d gs;
    const double s = regions.blend(points.row(p).transpose(), &gs);
    for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e) {
      const double psi = basis.value[size_t(e)];
      basis.value[size_t(e)] = s * psi;
      if (!basis.gradient.empty()) basis.gradient[size_t(e)] = s * basis.gradient[size_t(e)] + psi * gs;
    }
  });
}

/// Handle weights at P points: W is P x n (eigenmodes first, then driven handles),
/// gradient is P x 3n ([dW_0/dX, dW_0/dY, dW_0/dZ, dW_1/dX, ...]).
struct HandleWeights {
  RowMatrixX W;
  RowMatrixX gradient;
};

struct SkinningBasis {
  rkpm::KernelSet kernels;
  rkpm::BasisOptions basis_options;
  BoundaryRegions regions;
  MatrixX coefficients;         ///< K x m, zero rows for kernels left out of the eigenproblem
  MatrixX driven_coefficients;  ///< K x n_driven

  long modes() const { return coefficients.cols(); }
  long driven_handles() const { return driven_coefficients.cols(); }
  long handles() const { return modes() + driven_handles(); }

  /// Weights of the first `use_modes` eigenmodes (all if negative) and every driven handle.
  /// With `uncovered` given, a point the kernels do not cover is flagged there instead of
  /// throwing, unless it lies inside a held or driven region (blend 0: its mode weights are 0).
  HandleWeights evaluate(const Points& points, long use_modes = -1, bool with_gradients = true,
                         std::vector<char>* uncovered = nullptr) const {
    const long m = use_modes < 0 ? modes() : std::min(use_modes, modes());
    const long nd = driven_handles(), n = m + nd;
    rkpm::BasisOptions opts = basis_options;
    opts.with_gradients = with_gradients;
    rkpm::BasisAtPoints basis = rkpm::evaluate_rkpm_basis(kernels, points, opts, nullptr, uncovered);
    apply_blend(regions, points, basis);
    if (uncovered && !regions.empty())
      for (long p = 0; p < points.rows(); ++p) {
        Eigen::Vector3d g;
        if ((*uncovered)[size_t(p)] && regions.blend(points.row(p).transpose(), &g) == 0.0) (*uncovered)[size_t(p)] = 0;
      }
    HandleWeights out;
    out.W.setZero(points.rows(), n);
    if (with_gradients) out.gradient.setZero(points.rows(), 3 * n);
    tbb::parallel_for(0L, points.rows(), [&](long p) {
      const Eigen::Vector3d x = points.row(p).transpose();
      for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e) {
        const int k = basis.col[size_t(e)];
        const double v = basis.value[size_t(e)];
        for (long j = 0; j < m; ++j) out.W(p, j) += v * coefficients(k, j);
        for (long r = 0; r < nd; ++r) out.W(p, m + r) += v * driven_coefficients(k, r);
        if (with_gradients) {
          const Eigen::Vector3d& g = basis.gradient[size_t(e)];
          for (long j = 0; j < m; ++j) out.gradient.block<1, 3>(p, 3 * j) += coefficients(k, j) * g.transpose();
          for (long r = 0; r < nd; ++r) out.gradient.block<1, 3>(p, 3 * (m + r)) += driven_coefficients(k, r) * g.transpose();
        }
      }
      for (long r = 0; r < nd; ++r) {
        Eigen::Vector3d gb;
        out.W(p, m + r) += regions.driven_profile(size_t(r), x, &gb);
        if (with_gradients) out.gradient.block<1, 3>(p, 3 * (m + r)) += gb.transpose();
      }
    });
    return out;
  }
};

}  // namespace freeform::modes
