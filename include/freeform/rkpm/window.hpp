#pragma once
// The kernel window phi(q), q = |X - X_k| / a_k: a Gaussian exp(-q^2 / sigma^2) multiplied by
// (1 - q^2)^2 so that it and its first derivative vanish at the support radius (q = 1). The
// plain truncated Gaussian of the paper has a kink there, which makes grad Psi discontinuous
// and costs quadrature accuracy; compact support keeps Hw and M sparse (METHOD.md section 2).
#include <cmath>

namespace freeform::rkpm {

struct GaussianWindow {
  double sigma = 0.5;  ///< Gaussian width relative to the support radius

  /// phi(q) for q >= 0; zero for q >= 1.
  double value(double q) const {
    if (q >= 1.0) return 0.0;
    const double t = 1.0 - q * q;
    return std::exp(-q * q / (sigma * sigma)) * t * t;
  }
  /// d phi / d q.
  double derivative(double q) const {
    if (q >= 1.0) return 0.0;
    const double t = 1.0 - q * q, s2 = sigma * sigma;
    return std::exp(-q * q / s2) * t * (-2.0 * q / s2 * t - 4.0 * q);
  }
};

}  // namespace freeform::rkpm
