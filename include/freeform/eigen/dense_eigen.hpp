#pragma once
// Dense path: Eigen's generalized self-adjoint solver (Cholesky of M, then a symmetric QR).
// O(K^3): for small K, and for validating the ARPACK path in the tests.
#include "freeform/eigen/eigen_result.hpp"

namespace freeform::eigen {

/// The nev smallest eigenpairs of Hw v = lambda M v; throws freeform::Error when nev exceeds
/// the kernel count or M is not positive definite.
EigenResult solve_dense(const SparseMatrix& Hw, const SparseMatrix& M, int nev);

}  // namespace freeform::eigen
