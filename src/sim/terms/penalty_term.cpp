// Definitions behind sim/terms/penalty_term.hpp.
#include "freeform/sim/terms/penalty_term.hpp"

namespace freeform::sim {

PenaltyTerm::PenaltyTerm(SkinnedPoints points, VectorX stiffness)
    : points_(std::move(points)), stiffness_(std::move(stiffness)) {
  S_ = points_.a * stiffness_.asDiagonal() * points_.a.transpose();
}

void PenaltyTerm::set_target(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  explicit_target_ = true;
  R_ = R;
  t_ = t;
}

double PenaltyTerm::evaluate(const HandleMatrix& Z, double clock, bool is_static, HandleMatrix* gradient,
                             MatrixX* hessian) const {
  const auto [R, t] = explicit_target_ ? std::pair{R_, t_} : motion_.at(clock, is_static);
  double E = 0;
  for (long i = 0; i < points_.size(); ++i) {
    const Eigen::Vector3d X = points_.rest.row(i).transpose();
    const Eigen::Vector3d d = X + Z * points_.a.col(i) - (R * X + t);
    E += 0.5 * stiffness_(i) * d.squaredNorm();
    if (gradient) *gradient += stiffness_(i) * d * points_.a.col(i).transpose();
  }
  if (hessian) {
    const long N4 = S_.rows();
    for (int r = 0; r < 3; ++r) hessian->block(r * N4, r * N4, N4, N4) += S_;
  }
  return E;
}

}  // namespace freeform::sim
