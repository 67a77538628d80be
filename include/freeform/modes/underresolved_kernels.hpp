#pragma once
// Build stage: dropping the kernels the quadrature cannot resolve.
//
// A node whose support only grazes the body (the window's tail on a few points of a thin arm)
// has a shape function that varies faster over the body than the quadrature can resolve: its
// Rayleigh length l_k = (sum V Psi_k^2 / sum V |grad Psi_k|^2)^(1/2) is below h_q / pi (a grid
// of spacing h_q resolves waves of length 2 h_q at best). Such functions add nothing the
// quadrature sees but Rayleigh quotients up to 2e8 times the median (the anchor), which made
// the zero-mode count (relative to the spectrum's top) flag the anchor's true lowest mode as
// spurious and refine every point 8x. They are dropped and the basis re-evaluated at the points
// they covered (any node subset with invertible moment matrices still reproduces linear fields);
// elsewhere the shape functions do not change.
#include "freeform/core/types.hpp"
#include "freeform/rkpm/rkpm_basis.hpp"

namespace freeform::modes {

/// The kernels whose Rayleigh length over the quadrature is below h_q / pi (1 = keep).
std::vector<char> resolved_kernels(const rkpm::BasisAtPoints& basis, const VectorX& volumes, double quad_spacing);

/// Drops the kernels with keep[k] == 0 from `kernels` and `basis` (evaluated at `points` with
/// `options`), re-evaluating the rows of the points a dropped kernel covered. `moment` is raised
/// to the re-evaluated rows' worst condition when that is worse. Returns the number dropped.
long drop_kernels(const std::vector<char>& keep, const Points& points, const rkpm::BasisOptions& options,
                  rkpm::KernelSet& kernels, rkpm::BasisAtPoints& basis, rkpm::MomentStats& moment);

}  // namespace freeform::modes
