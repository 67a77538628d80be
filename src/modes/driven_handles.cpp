// Driven handles of boundary-aware modes (modes/driven_handles.hpp).
#include "freeform/modes/driven_handles.hpp"

#include "freeform/eigen/sparse_cholesky.hpp"

namespace freeform::modes {

MatrixX driven_handle_coefficients(const BoundaryRegions& regions, const rkpm::BasisAtPoints& basis,
                                   const Points& points, const VectorX& wh, const SparseMatrix& Hw) {
  const long nd = long(regions.driven.size());
  if (nd == 0) return MatrixX(basis.cols, 0);
  MatrixX rhs = MatrixX::Zero(basis.cols, nd);
  for (long p = 0; p < basis.rows; ++p) {
    for (long r = 0; r < nd; ++r) {
      Eigen::Vector3d gb;
      regions.driven_profile(size_t(r), points.row(p).transpose(), &gb);
      if (gb.isZero()) continue;
      for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e)
        rhs(basis.col[size_t(e)], r) -= wh(p) * basis.gradient[size_t(e)].dot(gb);
    }
  }
  return eigen::solve_spd(Hw, rhs);
}

}  // namespace freeform::modes
