#pragma once
// Result of the generalized eigenproblem Hw v = lambda M v (METHOD.md section 4), and the
// checks every solver's output goes through: M-orthonormalisation, a fixed sign, residuals.
#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <string>

#include "freeform/core/types.hpp"

namespace freeform::eigen {

struct EigenResult {
  VectorX eigenvalues;    ///< m, ascending (1/s^2 when Hw is in Pa and M in kg/m^3)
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
inline void finish_eigen_result(const SparseMatrix& Hw, const SparseMatrix& M, EigenResult& r) {
  MatrixX& C = r.vectors;
  const MatrixX MC = M * C;
  MatrixX G = C.transpose() * MC;
  G = 0.5 * (G + G.transpose()).eval();
  const Eigen::LLT<MatrixX> llt(G);
  if (llt.info() == Eigen::Success) {
    const MatrixX R = llt.matrixU();
    C = R.triangularView<Eigen::Upper>().solve<Eigen::OnTheRight>(C);
  }
  for (long j = 0; j < C.cols(); ++j) {
    Eigen::Index at;
    C.col(j).cwiseAbs().maxCoeff(&at);
    if (C(at, j) < 0) C.col(j) *= -1;
  }
  const MatrixX HC = Hw * C, MC2 = M * C;
  // normalised by the matrices' 1-norms (max column sum), as LAPACK's backward errors are, so
  // the constant mode (lambda = 0, Hw v ~ rounding) gets a meaningful figure too
  auto norm1 = [](const SparseMatrix& A) {
    double best = 0;
    for (long c = 0; c < A.outerSize(); ++c) {
      double sum = 0;
      for (SparseMatrix::InnerIterator it(A, c); it; ++it) sum += std::abs(it.value());
      best = std::max(best, sum);
    }
    return best;
  };
  const double nH = norm1(Hw), nM = norm1(M);
  r.residuals.resize(C.cols());
  for (long j = 0; j < C.cols(); ++j) {
    const double lam = r.eigenvalues(j);
    const double num = (HC.col(j) - lam * MC2.col(j)).norm();
    const double den = (nH + std::abs(lam) * nM) * C.col(j).norm();
    r.residuals(j) = den > 0 ? num / den : num;
  }
  r.orthonormality_error = (C.transpose() * MC2 - MatrixX::Identity(C.cols(), C.cols())).cwiseAbs().maxCoeff();
}

}  // namespace freeform::eigen
