#pragma once
// Build stage: counting spurious zero-energy modes.
//
// A free basis has one zero eigenvalue per separate part of the body (the constant weight over
// that part: its rigid and affine motion), a boundary-aware one none for the parts the held or
// driven regions reach. More are weight fields the quadrature cannot see (peaks at isolated
// points), a sign of under-integration. Zero means below 1e-11 of the largest diagonal ratio
// Hw_ii / M_ii (the round-off of the spectrum's top).
#include "freeform/core/types.hpp"
#include "freeform/rkpm/rkpm_basis.hpp"

namespace freeform::modes {

/// Zero eigenvalues of `eigenvalues` beyond the `expected_zero` ones (free_parts).
long count_spurious_modes(const SparseMatrix& Hw, const SparseMatrix& M, const VectorX& eigenvalues, long expected_zero);

/// The separate parts of the body as the basis sees them (kernels linked when their supports
/// share a quadrature point) whose constant weight costs no energy: Hw 1_part = 0 (to 1e-9 of
/// Hw's largest entry), i.e. no held or driven region reaches them. Columns of `basis` are Hw's.
long free_parts(const SparseMatrix& Hw, const rkpm::BasisAtPoints& basis, long* parts = nullptr);

}  // namespace freeform::modes
