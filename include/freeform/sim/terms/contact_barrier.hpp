#pragma once
// The two scalar functions of incremental potential contact (IPC; Li et al. 2020) that every
// contact term shares (ground_contact_term.hpp, collider_contact_term.hpp):
//   the log barrier  b(d) = -(d - dhat)^2 ln(d / dhat) for 0 < d < dhat, 0 beyond,
//   which grows without bound as the gap d closes, so no accepted step crosses d = 0;
//   the smoothed slip norm  f0(y) = -y^3 / (3 eps^2) + y^2 / eps + eps / 3 for y < eps, y beyond,
//   whose derivative f1 rises from 0 to 1 over slips below eps = v_slip h: a contact sticks
//   while its tangential force stays below mu lambda and slides with mu lambda otherwise.
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim::contact {

/// A Newton step or a collider move keeps every gap above this fraction of what it was, or of
/// the barrier distance for a point farther away (so a body carried by a collider, which ends at
/// its start's gap, is not stopped a tenth of the carry short).
inline constexpr double kKeptGap = 0.1;
/// A start closer than this fraction of the barrier distance counts as touching: rounding
/// decides whether a point on a surface is at distance 0 or 1e-17 from it, and neither is a gap.
inline constexpr double kTouching = 1e-3;

/// The gap a step may close a pair's gap d0 down to (dh: the barrier distance): a tenth of it
/// (kKeptGap), but never below the touching distance kTouching dh. The log barrier gains only
/// about kappa dh^2 ln 10 per decade the gap closes, so a single vertex taking an impact (a
/// stiff reduced body lands on one vertex) could otherwise lose a decade every Newton iteration
/// until rounding lets the surfaces cross: the box scene's cow reached gaps of 1e-20 m.
inline double floor_gap(double d0, double dh) {
  const double tenth = kKeptGap * std::min(d0, dh);
  return d0 > kTouching * dh ? std::max(tenth, kTouching * dh) : tenth;
}

inline double barrier(double d, double dh) { return -(d - dh) * (d - dh) * std::log(d / dh); }
inline double barrier_slope(double d, double dh) { return -2 * (d - dh) * std::log(d / dh) - (d - dh) * (d - dh) / d; }
inline double barrier_curvature(double d, double dh) {
  return -2 * std::log(d / dh) - 4 * (d - dh) / d + (d - dh) * (d - dh) / (d * d);
}

/// The friction potential of one contact for the tangential slip u (2-vector): f0(|u|), its
/// gradient f1(|u|)/|u| u and IPC's positive semi-definite Hessian f1/y I - u u^T / (eps^2 y)
/// below eps (eigenvalues f1/y and 2 (1 - y/eps) / eps), f1/y (I - u u^T / y^2) beyond.
///
/// `upper_bound`: the Hessian f1/y I instead, the curvature of the quadratic in u that touches
/// f0(|u|) at u and lies above it everywhere (f0(sqrt(s)) is concave in s = |u|^2). Along u the
/// exact curvature is f1' (0 beyond eps), so a Newton step from a sliding contact whose answer
/// sticks overshoots the kink at u = 0 and the line search halves toward it; the bound's step
/// stops short of the kink instead, and near a sticking answer contracts quadratically (the
/// majorise-minimise step of iteratively reweighted least squares). Where the answer slides it
/// contracts only linearly, so Newton asks for it only after a backtracked step (newton_solver.cpp).
struct SlipPotential {
  double value = 0;
  Eigen::Vector2d gradient = Eigen::Vector2d::Zero();
  Eigen::Matrix2d hessian = Eigen::Matrix2d::Zero();
};

inline SlipPotential slip_potential(const Eigen::Vector2d& u, double eps, bool upper_bound = false) {
  SlipPotential out;
  const double y = u.norm();
  if (y >= eps) {
    out.value = y;
    out.gradient = u / y;
    out.hessian = Eigen::Matrix2d::Identity() / y;
    if (!upper_bound) out.hessian -= u * u.transpose() / (y * y * y);
  } else {
    out.value = -y * y * y / (3 * eps * eps) + y * y / eps + eps / 3;
    const double f1_over_y = -y / (eps * eps) + 2 / eps;
    out.gradient = f1_over_y * u;
    out.hessian = f1_over_y * Eigen::Matrix2d::Identity();
    if (y > 0 && !upper_bound) out.hessian -= u * u.transpose() / (eps * eps * y);
  }
  return out;
}

/// The change of k sample positions (k x 3) under a change D of the handles, from a^T (k x 4n,
/// column-major): one matrix-vector product per row of D. Each reads a^T once, contiguously;
/// a matrix product with three columns packs a^T (or a) into blocks first, which took a quarter
/// of a contact scene's time in a profile (docs/benchmarks.md).
inline Points sample_moves(const MatrixX& a_transposed, const HandleMatrix& D) {
  Points out(a_transposed.rows(), 3);
  for (int r = 0; r < 3; ++r) out.col(r).noalias() = a_transposed * D.row(r).transpose();
  return out;
}

/// Adds the terms of k contact samples to the reduced gradient and Hessian: sample j (column j
/// of A, 4n x k, its a_j) has the energy gradient g_j and the 3 x 3 symmetric Hessian
/// coefficient c_j in x, so dE/dZ = sum_j g_j a_j^T and the Hessian is sum_j c_j (x) a_j a_j^T,
/// one product A diag(c_rs) A^T per coefficient pair (r, s).
void add_sample_terms(const MatrixX& A, const std::vector<Eigen::Vector3d>& gradients,
                      const std::vector<Eigen::Matrix3d>& coefficients, HandleMatrix* gradient, MatrixX* hessian);

}  // namespace freeform::sim::contact
