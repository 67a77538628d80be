#pragma once
// Build stage: counting spurious zero-energy modes.
//
// A free basis has exactly one zero eigenvalue (the constant weight: rigid and affine motion),
// a boundary-aware one none. More are weight fields the quadrature cannot see (peaks at
// isolated points), a sign of under-integration. Zero means below 1e-11 of the largest diagonal
// ratio Hw_ii / M_ii (the round-off of the spectrum's top).
#include "freeform/core/types.hpp"

namespace freeform::modes {

/// Zero eigenvalues of `eigenvalues` beyond the `expected_zero` ones (1 free, 0 boundary-aware).
long count_spurious_modes(const SparseMatrix& Hw, const SparseMatrix& M, const VectorX& eigenvalues, long expected_zero);

}  // namespace freeform::modes
