#pragma once
// Build stage: the driven handles of boundary-aware modes (docs/design.md).
//
// A driven region gets a handle whose weight is 1 on the region and falls off through the blend
// (the 0/1 profile b_r); the handle's weight over the free material is its harmonic completion
// in the blended space, b_r + Psi D_r with Hw D_r = -Psi^T diag(wh) grad Psi . grad b_r, so that
// moving the handle costs the least elastic energy of any weight with that profile.
#include "freeform/modes/boundary_blend.hpp"
#include "freeform/rkpm/rkpm_basis.hpp"

namespace freeform::modes {

/// D (K x n_driven): the coefficients of every driven handle's completion over the kernels of
/// `basis` (the eigenproblem's, at `points`, blended), with `wh` = V (lambda + 4 mu) per point.
MatrixX driven_handle_coefficients(const BoundaryRegions& regions, const rkpm::BasisAtPoints& basis,
                                   const Points& points, const VectorX& wh, const SparseMatrix& Hw);

}  // namespace freeform::modes
