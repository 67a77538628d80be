// Skinning weights from the RKPM basis and the mode coefficients (modes/skinning_basis.hpp):
// compiled here, not inline in the header every simulation unit includes (docs/design.md).
#include "freeform/modes/skinning_basis.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>

#include "freeform/core/error.hpp"

namespace freeform::modes {

void apply_blend(const BoundaryRegions& regions, const Points& points, rkpm::BasisAtPoints& basis) {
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

HandleWeights SkinningBasis::evaluate(const Points& points, long use_modes, bool with_gradients,
                                   std::vector<char>* uncovered) const {
  const long m = use_modes < 0 ? modes() : std::min(use_modes, modes());
  rkpm::BasisOptions opts = basis_options;
  opts.with_gradients = with_gradients;
  rkpm::BasisAtPoints basis = rkpm::evaluate_rkpm_basis(kernels, points, opts, nullptr, uncovered);
  apply_blend(regions, points, basis);
  if (uncovered && !regions.empty())
    for (long p = 0; p < points.rows(); ++p) {
      Eigen::Vector3d g;
      if ((*uncovered)[size_t(p)] && regions.blend(points.row(p).transpose(), &g) == 0.0) (*uncovered)[size_t(p)] = 0;
    }
  return combine(basis, points, m, with_gradients);
}

HandleWeights SkinningBasis::combine(const rkpm::BasisAtPoints& basis, const Points& points, long use_modes,
                                     bool with_gradients, const std::vector<int>* kernel_of) const {
  const long m = use_modes < 0 ? modes() : std::min(use_modes, modes());
  const long nd = driven_handles(), n = m + nd;
  require(basis.rows == points.rows() && (!with_gradients || basis.gradient.size() == basis.value.size()),
          "SkinningBasis::combine: the basis must have a row per point (and gradients when they are asked for)");
  HandleWeights out;
  out.W.setZero(points.rows(), n);
  if (with_gradients) out.gradient.setZero(points.rows(), 3 * n);
  tbb::parallel_for(0L, points.rows(), [&](long p) {
    const Eigen::Vector3d x = points.row(p).transpose();
    for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e) {
      const int k = kernel_of ? (*kernel_of)[size_t(basis.col[size_t(e)])] : basis.col[size_t(e)];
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

}  // namespace freeform::modes
