#pragma once
// Central finite differences of a reduced Simulator's objective, shared by the energy tests.
#include <algorithm>
#include <cmath>

#include "freeform/sim/simulator.hpp"

namespace fft {

struct FdErrors {
  double gradient = 0, hessian = 0;        ///< largest absolute deviation
  double gradient_scale = 0, hessian_scale = 0;  ///< largest exact entry
};

/// Compares the objective's gradient and Hessian at Z with central differences of the
/// objective and the gradient, every `stride`-th coordinate.
inline FdErrors objective_fd_errors(freeform::sim::Simulator& S, const freeform::sim::HandleMatrix& Z, long stride,
                                    double eps = 1e-6) {
  using freeform::sim::HandleMatrix;
  HandleMatrix G;
  freeform::MatrixX H;
  S.objective(Z, &G, &H);
  FdErrors e;
  e.gradient_scale = G.cwiseAbs().maxCoeff();
  e.hessian_scale = H.cwiseAbs().maxCoeff();
  const long N4 = Z.cols();
  for (int r = 0; r < 3; ++r)
    for (long c = 0; c < N4; c += stride) {
      HandleMatrix Zp = Z, Zm = Z, Gp, Gm;
      Zp(r, c) += eps;
      Zm(r, c) -= eps;
      const double fd = (S.objective(Zp, &Gp, nullptr) - S.objective(Zm, &Gm, nullptr)) / (2 * eps);
      e.gradient = std::max(e.gradient, std::abs(fd - G(r, c)));
      const HandleMatrix dG = (Gp - Gm) / (2 * eps);
      for (int rr = 0; rr < 3; ++rr)
        for (long cc = 0; cc < N4; ++cc) e.hessian = std::max(e.hessian, std::abs(dG(rr, cc) - H(r * N4 + c, rr * N4 + cc)));
    }
  return e;
}

}  // namespace fft
