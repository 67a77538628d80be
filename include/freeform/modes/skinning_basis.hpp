#pragma once
// Skinning weights as functions of the rest position: W_j(X) = s(X) sum_k Psi_k(X) C_kj for
// the eigenmodes, and b_r(X) + s(X) sum_k Psi_k(X) D_kr for driven handles
// (METHOD.md section 4, boundary_blend.hpp). This is what /basis of a mode file holds, so
// weights and their gradients can be evaluated anywhere: quadrature points, mesh vertices,
// splat centres, probe points.
#include <memory>

#include "freeform/core/types.hpp"
#include "freeform/modes/boundary_blend.hpp"
#include "freeform/rkpm/rkpm_basis.hpp"

namespace freeform::modes {

/// Multiplies every shape function by the blend s(X): values s Psi, gradients s grad Psi + Psi grad s.
void apply_blend(const BoundaryRegions& regions, const Points& points, rkpm::BasisAtPoints& basis);

/// Handle weights at P points: W is P x n (eigenmodes first, then driven handles),
/// gradient is P x 3n ([dW_0/dX, dW_0/dY, dW_0/dZ, dW_1/dX, ...]).
struct HandleWeights {
  RowMatrixX W;
  RowMatrixX gradient;
};

struct SkinningBasis {
  rkpm::KernelSet kernels;
  rkpm::BasisOptions basis_options;
  BoundaryRegions regions;
  MatrixX coefficients;         ///< K x m, zero rows for kernels left out of the eigenproblem
  MatrixX driven_coefficients;  ///< K x n_driven
  /// Modes on other kernels that follow these (before the driven handles), none in a mode file:
  /// the error estimate's space of the file's modes and a finer build's (enlarged_modes.hpp).
  /// It has no driven handles of its own.
  std::shared_ptr<const SkinningBasis> appended;

  long own_modes() const { return coefficients.cols(); }
  long modes() const { return own_modes() + (appended ? appended->modes() : 0); }
  long driven_handles() const { return driven_coefficients.cols(); }
  long handles() const { return modes() + driven_handles(); }

  /// Weights of the first `use_modes` eigenmodes (all if negative) and every driven handle.
  /// With `uncovered` given, a point the kernels do not cover is flagged there instead of
  /// throwing, unless it lies inside a held or driven region (blend 0: its mode weights are 0).
  HandleWeights evaluate(const Points& points, long use_modes = -1, bool with_gradients = true,
                         std::vector<char>* uncovered = nullptr) const;

  /// evaluate's last step for the own modes (at most own_modes() of them): the weights at
  /// `points` from their blended basis `blended` (in hand
  /// where the basis was needed anyway: the build's quadrature). Its columns are kernel indices,
  /// or `kernel_of[column]` when given (a basis restricted to some kernels; the others must have
  /// zero coefficients, so the sums are evaluate's to the bit).
  HandleWeights combine(const rkpm::BasisAtPoints& blended, const Points& points, long use_modes, bool with_gradients,
                        const std::vector<int>* kernel_of = nullptr) const;
};

}  // namespace freeform::modes
