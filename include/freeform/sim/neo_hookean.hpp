#pragma once
// The stable Neo-Hookean density of METHOD.md section 5 (Smith et al. 2018 form):
//   Psi(F) = 1/2 [ lambda_bar (J - gamma)^2 + mu_bar tr(F^T F) - E0 ],  J = det F,
//   mu_bar = mu, lambda_bar = lambda + mu, gamma = 1 + mu_bar / lambda_bar, Psi(I) = 0,
// stress-free at rest and equal to linear elasticity with (lambda, mu) to first order; a
// polynomial in F, so finite for inverted F. Derivatives use vec(F) in column-major order,
// index r + 3 s for F(r, s).
#include <Eigen/Dense>

namespace freeform::sim {

using Mat3 = Eigen::Matrix3d;
using Mat9 = Eigen::Matrix<double, 9, 9>;

struct NeoHookean {
  double lambda = 0, mu = 0;

  double lambda_bar() const { return lambda + mu; }
  double gamma() const { return 1.0 + mu / lambda_bar(); }

  // Psi and P from the displacement gradient H = F - I. The form at the top of this file adds O(mu)
  // terms that cancel to the O(mu |H|^2) energy (mu tr(F^T F) - 3 mu, and mu F - mu cof F in
  // P), so it carries a rounding error of about eps mu per point whatever the strain: on the
  // 1:100 thin plate (E = 1.5e11) that error summed over 1e5 points outweighed the decrease of a
  // Newton step near the answer, and the line search failed on one CPU and not on another.
  // With d = J - 1 = tr H + i2(H) + det H and lambda_bar (1 - gamma) = -mu:
  //   Psi = 1/2 lambda_bar d^2 - mu (i2(H) + det H) + 1/2 mu |H|^2,
  //   P   = mu (H + H^T - tr(H) I - cof H) + lambda_bar d cof F,   cof F = I + tr(H) I - H^T + cof H,
  // every term O(|H|) or smaller, so the error is eps relative to the strain's own terms.

  /// Psi(I + H).
  double energy_of_displacement(const Mat3& H) const {
    const double d = volume_change(H);
    return 0.5 * lambda_bar() * d * d - mu * (second_invariant(H) + H.determinant()) + 0.5 * mu * H.squaredNorm();
  }

  /// P(I + H).
  Mat3 stress_of_displacement(const Mat3& H) const {
    const Mat3 cofH = cofactor(H);
    const Mat3 small = H + H.transpose() - H.trace() * Mat3::Identity() - cofH;  // mu-part: F - cof F
    return mu * small + (lambda_bar() * volume_change(H)) * (Mat3::Identity() - small + H);
  }

  double energy(const Mat3& F) const { return energy_of_displacement(F - Mat3::Identity()); }

  /// J - 1 at F = I + H, without the cancellation of det(F) - 1.
  static double volume_change(const Mat3& H) { return H.trace() + second_invariant(H) + H.determinant(); }

  /// The sum of H's principal 2 x 2 minors.
  static double second_invariant(const Mat3& H) {
    return H(0, 0) * H(1, 1) - H(0, 1) * H(1, 0) + H(1, 1) * H(2, 2) - H(1, 2) * H(2, 1) + H(0, 0) * H(2, 2) -
           H(0, 2) * H(2, 0);
  }

  /// dJ/dF = cofactor matrix (columns f1 x f2, f2 x f0, f0 x f1).
  static Mat3 cofactor(const Mat3& F) {
    Mat3 C;
    C.col(0) = F.col(1).cross(F.col(2));
    C.col(1) = F.col(2).cross(F.col(0));
    C.col(2) = F.col(0).cross(F.col(1));
    return C;
  }

  /// First Piola-Kirchhoff stress P = dPsi/dF.
  Mat3 stress(const Mat3& F) const { return stress_of_displacement(F - Mat3::Identity()); }

  /// d^2 J / dvec(F)^2: block (s, t) is d(cofactor column s)/d(column t).
  static Mat9 determinant_hessian(const Mat3& F) {
    auto cross = [](const Eigen::Vector3d& a) {
      Mat3 m;
      m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
      return m;
    };
    Mat9 HJ = Mat9::Zero();
    const Eigen::Vector3d f0 = F.col(0), f1 = F.col(1), f2 = F.col(2);
    HJ.block<3, 3>(0, 3) = -cross(f2);
    HJ.block<3, 3>(0, 6) = cross(f1);
    HJ.block<3, 3>(3, 0) = cross(f2);
    HJ.block<3, 3>(3, 6) = -cross(f0);
    HJ.block<3, 3>(6, 0) = -cross(f1);
    HJ.block<3, 3>(6, 3) = cross(f0);
    return HJ;
  }

  /// d^2 Psi / dvec(F)^2 (9 x 9), exact (not projected).
  Mat9 hessian(const Mat3& F) const {
    const Mat3 C = cofactor(F);
    Eigen::Matrix<double, 9, 1> g;
    for (int s = 0; s < 3; ++s) g.segment<3>(3 * s) = C.col(s);
    const double lb = lambda_bar();
    return mu * Mat9::Identity() + lb * (g * g.transpose()) + lb * (F.determinant() - gamma()) * determinant_hessian(F);
  }

  /// The Hessian with negative eigenvalues clamped to zero (positive semi-definite).
  Mat9 projected_hessian(const Mat3& F) const;
};

}  // namespace freeform::sim
