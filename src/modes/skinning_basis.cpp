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
  // The basis at a point holds every kernel reaching it (tens, with gradients): a capture's
  // million points at once took 2 GB, so large sets go through in chunks of 2^16 points.
  constexpr long chunk = 1L << 16;
  if (points.rows() > chunk) {
    HandleWeights out;
    out.W.resize(points.rows(), m + driven_handles());
    if (with_gradients) out.gradient.resize(points.rows(), 3 * (m + driven_handles()));
    if (uncovered) uncovered->assign(size_t(points.rows()), 0);
    for (long first = 0; first < points.rows(); first += chunk) {
      const long rows = std::min(chunk, points.rows() - first);
      std::vector<char> part;
      const HandleWeights w = evaluate(points.middleRows(first, rows), m, with_gradients, uncovered ? &part : nullptr);
      out.W.middleRows(first, rows) = w.W;
      if (with_gradients) out.gradient.middleRows(first, rows) = w.gradient;
      if (uncovered) std::copy(part.begin(), part.end(), uncovered->begin() + first);
    }
    return out;
  }
  rkpm::BasisOptions opts = basis_options;
  opts.with_gradients = with_gradients;
  rkpm::BasisAtPoints basis = rkpm::evaluate_rkpm_basis(kernels, points, opts, nullptr, uncovered);
  apply_blend(regions, points, basis);
  if (uncovered && !regions.empty())
    for (long p = 0; p < points.rows(); ++p) {
      Eigen::Vector3d g;
      if ((*uncovered)[size_t(p)] && regions.blend(points.row(p).transpose(), &g) == 0.0) (*uncovered)[size_t(p)] = 0;
    }
  const long own = std::min(m, own_modes());
  HandleWeights out = combine(basis, points, own, with_gradients);
  if (m == own) return out;
  // the appended modes between the own ones and the driven handles
  require(appended->driven_handles() == 0, "SkinningBasis: an appended basis has no driven handles of its own");
  std::vector<char> theirs;
  const HandleWeights more = appended->evaluate(points, m - own, with_gradients, uncovered ? &theirs : nullptr);
  if (uncovered)
    for (size_t p = 0; p < theirs.size(); ++p) (*uncovered)[p] = char((*uncovered)[p] || theirs[p]);
  const long nd = driven_handles(), extra = m - own;
  HandleWeights all;
  all.W.resize(points.rows(), m + nd);
  all.W << out.W.leftCols(own), more.W, out.W.rightCols(nd);
  if (with_gradients) {
    all.gradient.resize(points.rows(), 3 * (m + nd));
    all.gradient << out.gradient.leftCols(3 * own), more.gradient.leftCols(3 * extra), out.gradient.rightCols(3 * nd);
  }
  return all;
}

HandleWeights SkinningBasis::combine(const rkpm::BasisAtPoints& basis, const Points& points, long use_modes,
                                     bool with_gradients, const std::vector<int>* kernel_of) const {
  const long m = use_modes < 0 ? own_modes() : std::min(use_modes, own_modes());
  const long nd = driven_handles(), n = m + nd;
  require(basis.rows == points.rows() && (!with_gradients || basis.gradient.size() == basis.value.size()),
          "SkinningBasis::combine: the basis must have a row per point (and gradients when they are asked for)");
  HandleWeights out;
  out.W.setZero(points.rows(), n);
  if (with_gradients) out.gradient.setZero(points.rows(), 3 * n);
  // the coefficients transposed, so that a kernel's are contiguous: each basis entry adds one
  // contiguous row to W and one 3 x n outer product to the point's gradient row
  const MatrixX Ct = coefficients.leftCols(m).transpose(), Dt = driven_coefficients.transpose();
  tbb::parallel_for(0L, points.rows(), [&](long p) {
    const Eigen::Vector3d x = points.row(p).transpose();
    auto w = out.W.row(p);
    Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic>> grad(out.gradient.row(p).data(), 3, with_gradients ? n : 0);
    for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e) {
      const int k = kernel_of ? (*kernel_of)[size_t(basis.col[size_t(e)])] : basis.col[size_t(e)];
      const double v = basis.value[size_t(e)];
      w.head(m).noalias() += v * Ct.col(k).transpose();
      if (nd > 0) w.tail(nd).noalias() += v * Dt.col(k).transpose();
      if (with_gradients) {
        const Eigen::Vector3d& g = basis.gradient[size_t(e)];
        grad.leftCols(m).noalias() += g * Ct.col(k).transpose();
        if (nd > 0) grad.rightCols(nd).noalias() += g * Dt.col(k).transpose();
      }
    }
    for (long r = 0; r < nd; ++r) {
      Eigen::Vector3d gb;
      out.W(p, m + r) += regions.driven_profile(size_t(r), x, &gb);
      if (with_gradients) grad.col(m + r) += gb;
    }
  });
  return out;
}

}  // namespace freeform::modes
