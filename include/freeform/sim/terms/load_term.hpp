#pragma once
// External loads, linear in the handles (METHOD.md section 5):
//   E(Z) = -L : Z,   L = s (g m^T + P) + F,
// m = sum_q rho_q V_q a_q (the gravity moment, 4n), P = sum_i f_i a_i^T (pulls, 3 x 4n), both
// scaled by the static load fraction s (1 in dynamics), and F = sum_i f_i a_i^T the engine's
// point forces of the step (not scaled). Gradient -L; no Hessian.
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim {

class LoadTerm {
public:
  LoadTerm() = default;
  LoadTerm(const Eigen::Vector3d& gravity, VectorX gravity_moment)
      : gravity_(gravity), gravity_moment_(std::move(gravity_moment)),
        pulls_(HandleMatrix::Zero(3, gravity_moment_.size())), point_forces_(pulls_) {}

  /// Adds the total force f spread over skinned points with shares `share` (summing to 1).
  void add_pull(const SkinnedPoints& points, const VectorX& share, const Eigen::Vector3d& force) {
    pulls_ += force * (points.a * share).transpose();
  }
  /// Replaces the point forces (one row of `forces` per point of `points`); empty: none.
  void set_point_forces(const SkinnedPoints& points, const Points& forces) {
    point_forces_.setZero();
    if (forces.rows() > 0) point_forces_.noalias() = forces.transpose() * points.a.transpose();
  }

  /// E(Z) at load fraction `load`; adds the gradient to *gradient when given.
  double evaluate(const HandleMatrix& Z, double load, HandleMatrix* gradient) const {
    const HandleMatrix L = load * (gravity_ * gravity_moment_.transpose() + pulls_) + point_forces_;
    if (gradient) *gradient -= L;
    return -L.cwiseProduct(Z).sum();
  }

  const VectorX& gravity_moment() const { return gravity_moment_; }

private:
  Eigen::Vector3d gravity_ = Eigen::Vector3d::Zero();
  VectorX gravity_moment_;
  HandleMatrix pulls_, point_forces_;
};

}  // namespace freeform::sim
