#pragma once
// Degenerate eigenspaces, and the rule that makes every build's modes the same on every machine.
//
// A symmetric body has equal eigenvalues (a square beam's bending pairs, a cube's triples). An
// eigensolver returns any M-orthonormal basis of such an eigenspace, and which one depends on
// the CPU, the BLAS and the summation order: a build that keeps part of a cluster then keeps a
// machine-dependent mix, and even with whole clusters the stored weights differ from machine to
// machine by a rotation. So after the solve each cluster's basis is replaced by the one that
// diagonalises a fixed quadratic form,
//
//   S_ij = sum_p V_p rho_p g(u_p) w_i(x_p) w_j(x_p),   g(u) = sum_d (a_d u_d + b_d u_d^2),
//
// over the cluster's weight fields w = Psi C (u: the quadrature points in the box of the body,
// each axis scaled to [-1/2, 1/2]; distinct a_d, b_d), ordered by S's eigenvalues, and every
// mode's sign is fixed by a generic smooth function q: sum_p V_p rho_p q(u_p) w_j(x_p) > 0.
// Both depend only on the geometry and material. On an axis-aligned symmetric body S is
// diagonal in the axis-aligned modes (the beam keeps its y- and z-bending apart), and the
// linear terms of g leave no reflection symmetry that could keep two of its eigenvalues equal.
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/eigen/eigen_result.hpp"
#include "freeform/rkpm/rkpm_basis.hpp"

namespace freeform::modes {

/// Eigenpairs [begin, end) of an ascending spectrum whose eigenvalues are equal.
struct EigenCluster {
  long begin = 0, end = 0;
  long size() const { return end - begin; }
  bool contains(long j) const { return j >= begin && j < end; }
};

/// Relative tolerance under which two eigenvalues are one cluster.
inline constexpr double kClusterTolerance = 1e-6;

/// Runs of two or more consecutive eigenvalues equal to kClusterTolerance of the larger of
/// |lambda_a|, |lambda_b| and `floor` (the floor makes eigenvalues that are zero to rounding,
/// such as two spurious zero modes, one cluster).
std::vector<EigenCluster> find_eigen_clusters(const VectorX& eigenvalues, double floor);

/// What fixing the bases did.
struct ClusterBasisReport {
  long rotated_clusters = 0;  ///< clusters whose basis was fixed
  /// clusters whose form S has two eigenvalues within 1e-8 of its largest: the rule cannot tell
  /// those modes apart, so their mix is not fixed (a warning)
  std::vector<EigenCluster> unresolved;
};

/// Replaces the basis of every cluster in `clusters` by the rule above and fixes every mode's
/// sign, in place (eigenvalues become the Rayleigh quotients of the new vectors, ascending within
/// a cluster by S; residuals are recomputed when a cluster was rotated). `basis` holds the eigenproblem's shape functions
/// at `points` (with blending applied), `mass_weights` = V rho per point. A cluster must be
/// complete: pass only clusters that end before the last computed eigenpair.
ClusterBasisReport fix_mode_bases(const rkpm::BasisAtPoints& basis, const Points& points, const VectorX& mass_weights,
                                  const std::vector<EigenCluster>& clusters, const SparseMatrix& Hw,
                                  const SparseMatrix& M, eigen::EigenResult& result);

}  // namespace freeform::modes
