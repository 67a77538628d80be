#pragma once
// Result of the generalized eigenproblem Hw v = lambda M v (METHOD.md section 4), and the
// checks every solver's output goes through: M-orthonormalisation, a fixed sign, residuals.
#include <string>

#include "freeform/core/types.hpp"

namespace freeform::eigen {

struct EigenResult {
  VectorX eigenvalues;    ///< m, ascending (1/s^2 when Hw is in Pa and M in kg/m^3); the mode build orders
                          ///< each cluster of equal ones by its rule instead (modes/eigen_clusters.hpp)
  MatrixX vectors;        ///< K x m, M-orthonormal columns (C^T M C = I)
  VectorX residuals;      ///< m: |Hw v - lambda M v| / ((|Hw|_1 + |lambda| |M|_1) |v|), a backward error
  double orthonormality_error = 0;  ///< max |C^T M C - I|
  int iterations = 0;     ///< solver iterations (ARPACK restarts; 0 for the dense path)
  int operator_applications = 0;
  std::string solver;     ///< "arpack-shift-invert" or "dense"
  double sigma = 0;       ///< shift used
  double factor_seconds = 0;   ///< wall time of the Cholesky factorisation (ARPACK path)
  double iterate_seconds = 0;  ///< wall time of the iterations and Ritz vectors
};

/// Re-orthonormalises the columns of `C` in the M inner product (C <- C R^{-1}, C^T M C = R^T R),
/// makes the largest-magnitude entry of each column positive, and computes residuals.
void finish_eigen_result(const SparseMatrix& Hw, const SparseMatrix& M, EigenResult& r);

/// Recomputes r.residuals and r.orthonormality_error for r.vectors and r.eigenvalues.
void compute_residuals(const SparseMatrix& Hw, const SparseMatrix& M, EigenResult& r);

}  // namespace freeform::eigen
