#pragma once
// Dense path: Eigen's generalized self-adjoint solver (Cholesky of M, then a symmetric QR).
// O(K^3): for small K, and for validating the ARPACK path in the tests.
#include <Eigen/Eigenvalues>

#include "freeform/core/error.hpp"
#include "freeform/eigen/eigen_result.hpp"

namespace freeform::eigen {

inline EigenResult solve_dense(const SparseMatrix& Hw, const SparseMatrix& M, int nev) {
  require(nev >= 1 && nev <= Hw.rows(), "requested " + std::to_string(nev) + " modes but the basis has only " +
                                            std::to_string(Hw.rows()) + " kernels; lower --modes");
  const MatrixX A = MatrixX(Hw), B = MatrixX(M);
  Eigen::GeneralizedSelfAdjointEigenSolver<MatrixX> solver(A, B, Eigen::ComputeEigenvectors | Eigen::Ax_lBx);
  require(solver.info() == Eigen::Success, "the dense generalized eigen-solver failed (is M positive definite?)");
  EigenResult r;
  r.solver = "dense";
  r.eigenvalues = solver.eigenvalues().head(nev);
  r.vectors = solver.eigenvectors().leftCols(nev);
  finish_eigen_result(Hw, M, r);
  return r;
}

}  // namespace freeform::eigen
