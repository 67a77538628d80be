#pragma once
#include "freeform/core/types.hpp"

namespace freeform::eigen {

/// Solves A X = B for a sparse symmetric positive definite A with CHOLMOD.
/// Throws freeform::Error when A is not positive definite.
MatrixX solve_spd(const SparseMatrix& A, const MatrixX& B);

}  // namespace freeform::eigen
