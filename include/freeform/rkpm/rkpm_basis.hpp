#pragma once
// Reproducing kernel shape functions and their gradients at a set of points (METHOD.md
// section 2):
//   Psi_k(X) = H(0)^T M(X)^{-1} H((X - X_k)/a) phi_k(X),  M(X) = sum_k H H^T phi_k,
//   H(y) = [1, y1, y2, y3]^T,
// with d(M^{-1}) = -M^{-1} dM M^{-1} for the gradient. The result is linear-complete:
// sum_k Psi_k = 1 and sum_k Psi_k X_k = X to rounding. A moment matrix whose condition number
// exceeds the limit (too few, or coplanar, covering kernels) is an error naming the point;
// it is never inverted silently.
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/rkpm/kernel_set.hpp"
#include "freeform/rkpm/window.hpp"

namespace freeform::rkpm {

/// Shape-function values and gradients at P points in compressed rows: row p holds the
/// kernels covering point p (columns ascending) and Psi, dPsi/dx, dPsi/dy, dPsi/dz.
struct BasisAtPoints {
  long rows = 0, cols = 0;
  std::vector<long> row_start{0};  ///< P + 1 offsets
  std::vector<int> col;
  std::vector<double> value;
  std::vector<Eigen::Vector3d> gradient;

  long nonzeros() const { return long(col.size()); }
  /// Keeps the columns k with renumbered[k] >= 0, as column renumbered[k] (ascending in k),
  /// in place (no row grows): the basis is the largest thing a build holds.
  void keep_columns(const std::vector<int>& renumbered, long new_cols);
  /// As an Eigen sparse matrix (P x K) of values, for tests and products.
  SparseRowMatrix value_matrix() const;
};

/// The worst-conditioned moment matrix seen, and where.
struct MomentStats {
  double max_condition = 0;
  long worst_point = -1;
  Eigen::Vector3d worst_position = Eigen::Vector3d::Zero();
  int min_covering = 0;
};

struct BasisOptions {
  GaussianWindow window;
  /// error when cond(M(X)) exceeds this (the 2-norm condition number of the 4 x 4 moment matrix)
  double max_condition = 1e8;
  bool with_gradients = true;
};

/// Evaluates the RKPM shape functions of `kernels` at `points` (P x 3).
/// Throws freeform::Error if a point is covered by fewer than 4 kernels or its moment matrix
/// is ill-conditioned; `stats` (optional) receives the worst condition number and its place.
/// With `failed` given, such points are flagged there instead (their shape functions are 0).
BasisAtPoints evaluate_rkpm_basis(const KernelSet& kernels, const Points& points, const BasisOptions& options = {},
                                  MomentStats* stats = nullptr, std::vector<char>* failed = nullptr);

}  // namespace freeform::rkpm
