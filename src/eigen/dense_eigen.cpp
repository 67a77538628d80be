// Dense generalized eigen-solve (eigen/dense_eigen.hpp).
#include "freeform/eigen/dense_eigen.hpp"

#include <Eigen/Eigenvalues>

#include <string>

#include "freeform/core/error.hpp"

namespace freeform::eigen {

EigenResult solve_dense(const SparseMatrix& Hw, const SparseMatrix& M, int nev) {
  require(nev >= 1 && nev <= Hw.rows(), "requested " + std::to_string(nev) + " modes but the basis has only " +
                                            std::to_string(Hw.rows()) + " kernels; lower the setting modes");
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
