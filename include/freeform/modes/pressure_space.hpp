#pragma once
// The pressure space of the locking-free volumetric energy (docs/locking.md). Nearly
// incompressible material locks a reduced LBS model: asking det F = 1 at every cubature point
// is far more constraints than the few handles can meet without also resisting bending. The
// lambda part of the energy, 1/2 lambda (J - 1)^2, is therefore evaluated with J replaced by
// its mass-weighted L2 projection onto a small smooth space (a mixed / B-bar-like treatment,
// e.g. Hughes 1980 and the inf-sup argument of Brezzi & Fortin): tensor-product Legendre
// polynomials in the object's principal frame, with more degrees along longer axes. The space
// contains the constants, so a rigid motion (J = 1) still costs nothing.
#include <array>
#include <cmath>
#include <vector>

#include "freeform/core/types.hpp"

namespace freeform::modes {

struct PressureSpace {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< columns: principal directions, longest first
  Eigen::Vector3d half_extent = Eigen::Vector3d::Ones();
  std::vector<std::array<int, 3>> exponents;           ///< Legendre degree per axis, one entry per function

  long size() const { return long(exponents.size()); }
  bool empty() const { return exponents.empty(); }

  static double legendre(int n, double t) {
    double p0 = 1, p1 = t;
    if (n == 0) return p0;
    for (int k = 1; k < n; ++k) {
      const double p2 = ((2 * k + 1) * t * p1 - k * p0) / (k + 1);
      p0 = p1;
      p1 = p2;
    }
    return p1;
  }

  /// Values of the functions at the points (P x K).
  MatrixX evaluate(const Points& X) const {
    MatrixX phi(X.rows(), size());
    for (long p = 0; p < X.rows(); ++p) {
      const Eigen::Vector3d xi = (axes.transpose() * (X.row(p).transpose() - center)).cwiseQuotient(half_extent);
      for (long k = 0; k < size(); ++k) {
        double v = 1;
        for (int a = 0; a < 3; ++a) v *= legendre(exponents[size_t(k)][size_t(a)], xi(a));
        phi(p, k) = v;
      }
    }
    return phi;
  }
};

/// The space's frame for an object with material at X (volumes w): centred at the centroid,
/// axes the principal directions (mass-weighted PCA), longest first, and the half extents
/// along them. ffbuild stores it in the mode file (/pressure, docs/formats.md).
PressureSpace pressure_frame(const Points& X, const VectorX& w);

/// The functions of `frame` (its exponents are replaced) up to `max_degree` along the longest
/// axis, and along a shorter axis the degree its length affords relative to the longest
/// (round(max_degree * extent / longest extent), at least 1); products limited to total degree
/// `max_degree`.
PressureSpace with_degree(PressureSpace frame, int max_degree);

/// The default degree for m modes: 1 below m = 8, then the smallest d with m <= 2 * 4^d
/// (8 to 32: 2; 33 to 128: 3) -- the pressure space grows with the displacement space, as a
/// mixed method's must (too small: too soft at large m; too large: locked again). The switch
/// points are measured on the beam (docs/locking.md): the earlier floor(log4 m) switched too
/// late, and its bend error rose from 9.1e-6 at m = 32 to 2.3e-5 at m = 48 (now 3.4e-7).
int default_pressure_degree(long m);

/// The default space for an object with material at X (volumes w), of the given degree.
PressureSpace automatic_pressure_space(const Points& X, const VectorX& w, int max_degree);

}  // namespace freeform::modes
