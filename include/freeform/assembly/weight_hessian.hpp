#pragma once
// Weight-space Hessian and mass matrix of METHOD.md section 3:
//   Hw_ij = sum_q V_q (lambda_q + 4 mu_q) gradPsi_i(X_q) . gradPsi_j(X_q)
//   M_ij  = sum_q V_q rho_q Psi_i(X_q) Psi_j(X_q)
// Both come from one pass that gathers each row i from the points in kernel i's support into
// a thread-local dense accumulator, so rows are built in parallel without locks and without a
// triplet list (whose size would be sum_q n_q^2).
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/rkpm/rkpm_basis.hpp"

namespace freeform::assembly {

struct WeightSpaceMatrices {
  SparseMatrix hessian;  ///< Hw, K x K, symmetric positive semi-definite
  SparseMatrix mass;     ///< M, K x K, symmetric positive definite
};

/// stiffness_weight: V_q (lambda_q + 4 mu_q) per point; mass_weight: V_q rho_q per point.
WeightSpaceMatrices assemble_weight_space(const rkpm::BasisAtPoints& basis, const VectorX& stiffness_weight,
                                          const VectorX& mass_weight);

}  // namespace freeform::assembly
