#pragma once
// What the contact tests share: the stiff test cube, its surface samples, and the acceleration
// of a sliding body from its positions.
#include <Eigen/Dense>

#include <cstdio>
#include <vector>

#include "freeform/io/surface_output.hpp"
#include "freeform/modes/build_modes.hpp"

namespace fft {

/// A cube of side `a` (corner at the origin), six modes and the rest of the cluster the sixth cuts.
inline freeform::modes::ModeSet contact_cube(double a, double E, double rho) {
  freeform::modes::BuildSettings s;
  char input[64];
  std::snprintf(input, sizeof input, "box:%.17gx%.17gx%.17g", a, a, a);
  s.input = input;
  s.modes = 6;
  s.complete_clusters = true;  // a cube's equal eigenvalues: a cut cluster is an arbitrary mix, scale to scale
  s.kernel_spacing = a / 4;
  s.material = {E, 0.3, rho};
  return freeform::modes::build_modes(s);
}

/// The 0.5 m test cube, E = 1e8 Pa, 500 kg/m^3.
inline const freeform::modes::ModeSet& stiff_cube() {
  static const auto m = contact_cube(0.5, 1e8, 500);
  return m;
}

inline freeform::Points surface_samples(double a) { return freeform::io::box_surface({0, 0, 0}, {a, a, a}, 6).V; }

/// The acceleration 2 c2 of the least-squares x = c0 + c1 t + c2 t^2 over steps [from, to) of
/// positions x (one per step of h, x[k] at t = (k + 1) h).
inline double fitted_acceleration(const std::vector<double>& x, int from, int to, double h) {
  Eigen::MatrixXd A(to - from, 3);
  Eigen::VectorXd b(to - from);
  for (int k = from; k < to; ++k) {
    const double t = (k + 1) * h;
    A.row(k - from) << 1, t, t * t;
    b(k - from) = x[size_t(k)];
  }
  return 2 * A.colPivHouseholderQr().solve(b)(2);
}

}  // namespace fft
