// M-orthonormalisation, sign and residuals of an eigen-solver's output (eigen/eigen_result.hpp).
#include "freeform/eigen/eigen_result.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace freeform::eigen {

void finish_eigen_result(const SparseMatrix& Hw, const SparseMatrix& M, EigenResult& r) {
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
  compute_residuals(Hw, M, r);
}

void compute_residuals(const SparseMatrix& Hw, const SparseMatrix& M, EigenResult& r) {
  const MatrixX& C = r.vectors;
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
