#pragma once
// Stiff springs that hold or drive material the basis does not represent exactly:
//   E(Z) = 1/2 sum_i k_i |X_i + Z a_i - (R X_i + t)|^2
// over points X_i of the region, (R, t) the target motion at the current time (dynamics) or
// load fraction (static solves), or an explicit target an engine sets every frame. Gradient
// sum_i k_i d_i a_i^T; Hessian I_3 (x) S, S = sum_i k_i a_i a_i^T, constant.
#include "freeform/geometry/rigid_motion.hpp"
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim {

class PenaltyTerm {
public:
  PenaltyTerm() = default;
  /// Springs of stiffness `stiffness` (N/m, one per point) on `points` (a only), toward rest.
  PenaltyTerm(SkinnedPoints points, VectorX stiffness);

  /// Targets the motion from now on (instead of rest).
  void set_motion(const geometry::RigidMotion& motion) { motion_ = motion; }
  /// Targets x = R X + t from now on, whatever the motion says.
  void set_target(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);

  /// E(Z) with the target at `clock` (a time, or a load fraction when `is_static`); adds the
  /// gradient and Hessian when given.
  double evaluate(const HandleMatrix& Z, double clock, bool is_static, HandleMatrix* gradient, MatrixX* hessian) const;

  long size() const { return points_.size(); }

private:
  SkinnedPoints points_;
  VectorX stiffness_;
  MatrixX S_;  // sum_i k_i a_i a_i^T (4n x 4n)
  geometry::RigidMotion motion_;
  bool explicit_target_ = false;
  Eigen::Matrix3d R_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_ = Eigen::Vector3d::Zero();
};

}  // namespace freeform::sim
