// ARPACK reverse communication, mode 3 (generalized shift-invert): OP = (Hw - sigma M)^{-1} M,
// B = M. The Ritz vectors come back M-orthonormal; seupd maps the Ritz values back to lambda.
#include "freeform/eigen/arpack_shift_invert.hpp"

#include <Eigen/Cholesky>
#include <Eigen/CholmodSupport>
#include <arpack/arpack.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "freeform/core/error.hpp"
#include "freeform/core/timer.hpp"

namespace freeform::eigen {

EigenResult solve_arpack_shift_invert(const SparseMatrix& Hw, const SparseMatrix& M, int nev, double sigma,
                                      const ArpackOptions& options) {
  const a_int n = a_int(Hw.rows());
  require(nev >= 1 && nev < n, "requested " + std::to_string(nev) + " modes but the basis has only " +
                                   std::to_string(n) + " kernels (ARPACK needs fewer modes than kernels); lower the setting modes "
                                   "or decrease kernel.spacing");
  Stopwatch clock;
  const SparseMatrix shifted = (Hw - sigma * M).pruned();
  // A basis of a few thousand kernels with supports of 2-3 spacings makes Hw - sigma M nearly
  // dense after fill-in; there a dense Cholesky solves ~5x faster per ARPACK step than
  // CHOLMOD's supernodal one (measured, docs/benchmarks.md). Larger problems use CHOLMOD.
  const bool dense = n <= options.dense_factor_limit;
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholesky;
  Eigen::LLT<Eigen::MatrixXd> dense_cholesky;
  const char* failure = "could not factor Hw - sigma M (not positive definite: an empty basis row or a kernel that "
                        "reaches no quadrature point?)";
  if (dense) {
    dense_cholesky.compute(Eigen::MatrixXd(shifted));
    require(dense_cholesky.info() == Eigen::Success, std::string("dense Cholesky ") + failure);
  } else {
    cholesky.compute(shifted);
    require(cholesky.info() == Eigen::Success, std::string("CHOLMOD ") + failure);
  }
  auto solve = [&](const auto& rhs, auto&& out) {
    if (dense) {
      out = rhs;
      dense_cholesky.solveInPlace(out);
    } else {
      out = cholesky.solve(rhs);
    }
  };

  const double factor_seconds = clock.seconds();
  clock.restart();
  a_int ncv = options.ncv > 0 ? options.ncv : std::max<a_int>(2 * nev + 1, nev + 20);
  ncv = std::min<a_int>(ncv, n);
  const a_int ldv = n, lworkl = ncv * (ncv + 8);
  std::vector<double> resid(static_cast<size_t>(n), 0.0), v(size_t(n * ncv)), workd(size_t(3 * n)), workl(static_cast<size_t>(lworkl));
  // a deterministic start vector (ARPACK's random one changes between runs)
  for (a_int i = 0; i < n; ++i) resid[size_t(i)] = 1.0 + 0.1 * std::sin(0.7 * double(i));
  a_int iparam[11] = {0}, ipntr[14] = {0};
  iparam[0] = 1;                          // exact shifts
  iparam[2] = options.max_restarts;
  iparam[6] = 3;                          // mode 3: shift-invert, generalized
  a_int ido = 0, info = 1;                // info = 1: use resid as the start vector
  int applications = 0;
  Eigen::VectorXd tmp(n);
  while (true) {
    arpack::saupd(ido, arpack::bmat::generalized, n, arpack::which::largest_magnitude, nev, options.tolerance,
                  resid.data(), ncv, v.data(), ldv, iparam, ipntr, workd.data(), workl.data(), lworkl, info);
    Eigen::Map<Eigen::VectorXd> x(workd.data() + ipntr[0] - 1, n), y(workd.data() + ipntr[1] - 1, n);
    if (ido == -1) {
      tmp = M * x;
      solve(tmp, y);
      ++applications;
    } else if (ido == 1) {
      Eigen::Map<Eigen::VectorXd> Bx(workd.data() + ipntr[2] - 1, n);
      solve(Bx, y);
      ++applications;
    } else if (ido == 2) {
      y = M * x;
    } else {
      break;
    }
  }
  require(info >= 0, "ARPACK dsaupd failed with info = " + std::to_string(info));
  require(info != 1, "ARPACK did not converge in " + std::to_string(options.max_restarts) + " restarts (" +
                         std::to_string(iparam[4]) + " of " + std::to_string(nev) + " eigenpairs converged)");

  std::vector<a_int> select(static_cast<size_t>(ncv), 1);
  std::vector<double> d(static_cast<size_t>(nev)), z(size_t(n * nev));
  a_int info_e = 0;
  arpack::seupd(1, arpack::howmny::ritz_vectors, select.data(), d.data(), z.data(), ldv, sigma,
                arpack::bmat::generalized, n, arpack::which::largest_magnitude, nev, options.tolerance, resid.data(),
                ncv, v.data(), ldv, iparam, ipntr, workd.data(), workl.data(), lworkl, info_e);
  require(info_e == 0, "ARPACK dseupd failed with info = " + std::to_string(info_e));

  std::vector<int> order(static_cast<size_t>(nev));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return d[size_t(a)] < d[size_t(b)]; });
  EigenResult r;
  r.solver = "arpack-shift-invert";
  r.sigma = sigma;
  r.iterations = int(iparam[2]);
  r.operator_applications = applications;
  r.eigenvalues.resize(nev);
  r.vectors.resize(n, nev);
  const Eigen::Map<const Eigen::MatrixXd> Z(z.data(), n, nev);
  for (int j = 0; j < nev; ++j) {
    r.eigenvalues(j) = d[size_t(order[size_t(j)])];
    r.vectors.col(j) = Z.col(order[size_t(j)]);
  }
  finish_eigen_result(Hw, M, r);
  r.factor_seconds = factor_seconds;
  r.iterate_seconds = clock.seconds();
  return r;
}

}  // namespace freeform::eigen

#include "freeform/eigen/sparse_cholesky.hpp"

namespace freeform::eigen {

MatrixX solve_spd(const SparseMatrix& A, const MatrixX& B) {
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholesky;
  cholesky.compute(A);
  require(cholesky.info() == Eigen::Success, "CHOLMOD: the matrix is not positive definite");
  MatrixX X = cholesky.solve(B);
  require(X.allFinite(), "CHOLMOD: the solve produced non-finite values");
  return X;
}

}  // namespace freeform::eigen
