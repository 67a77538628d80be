#pragma once
// Implicit Euler's inertia in the incremental potential (METHOD.md section 5):
//   E(Z) = 1/(2 h^2) sum_r (Z - Z~)_r M_A (Z - Z~)_r^T,   Z~ = Z_n + h V_n,
// M_A = sum_q rho_q V_q a_q a_q^T the reduced mass (4n x 4n, the same for the three rows of Z).
// Gradient (Z - Z~) M_A / h^2; Hessian I_3 (x) M_A / h^2, constant.
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim {

class InertiaTerm {
public:
  InertiaTerm() = default;
  InertiaTerm(MatrixX mass, double time_step) : mass_(std::move(mass)), inv_h2_(1.0 / (time_step * time_step)) {}

  /// E(Z) about the prediction `predicted` (Z~); adds the gradient to *gradient and the Hessian
  /// to *hessian when given.
  double evaluate(const HandleMatrix& Z, const HandleMatrix& predicted, HandleMatrix* gradient, MatrixX* hessian) const {
    const HandleMatrix D = Z - predicted;
    const HandleMatrix DM = D * mass_;
    if (gradient) *gradient += inv_h2_ * DM;
    if (hessian) {
      const long N4 = mass_.rows();
      for (int r = 0; r < 3; ++r) hessian->block(r * N4, r * N4, N4, N4) += inv_h2_ * mass_;
    }
    return 0.5 * inv_h2_ * (DM.cwiseProduct(D)).sum();
  }

  /// 1/2 sum_r V_r M_A V_r^T.
  double kinetic(const HandleMatrix& velocity) const { return 0.5 * ((velocity * mass_).cwiseProduct(velocity)).sum(); }

  const MatrixX& mass() const { return mass_; }

private:
  MatrixX mass_;
  double inv_h2_ = 0;
};

}  // namespace freeform::sim
