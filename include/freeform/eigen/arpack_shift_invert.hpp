#pragma once
#include "freeform/eigen/eigen_result.hpp"

namespace freeform::eigen {

struct ArpackOptions {
  double tolerance = 1e-12;  ///< ARPACK's relative Ritz-value tolerance
  int max_restarts = 1000;
  int ncv = 0;               ///< Lanczos basis size; 0 picks max(2 nev + 1, nev + 20), capped at K
  long dense_factor_limit = 2500;  ///< factor densely (Eigen LLT) up to this many kernels, CHOLMOD above
};

/// The nev eigenpairs of Hw v = lambda M v closest to sigma (sigma < 0 below the spectrum of a
/// PSD Hw, so these are the smallest), by ARPACK's symmetric shift-invert mode 3 in the M
/// inner product, with CHOLMOD's Cholesky factorisation of Hw - sigma M.
/// Throws freeform::Error when the factorisation fails or ARPACK does not converge.
EigenResult solve_arpack_shift_invert(const SparseMatrix& Hw, const SparseMatrix& M, int nev, double sigma,
                                      const ArpackOptions& options = {});

}  // namespace freeform::eigen
