#pragma once
// A prescribed rigid motion of rest points (driven regions of scenes, for the reduced simulator
// and the FEM reference alike): x = R (X - c) + c + t, as a function of time (dynamics) or of
// the load fraction in [0, 1] (static solves).
#include <Eigen/Geometry>
#include <utility>

namespace freeform::geometry {

struct RigidMotion {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double angular_rate = 0;                             ///< rad/s (dynamics)
  double angle = 0;                                    ///< rad at load fraction 1 (static)
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  ///< m/s (dynamics)
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();    ///< m at load fraction 1 (static)

  /// (R, t) with x = R X + t at time `time` (dynamic) or load fraction `time` (static).
  std::pair<Eigen::Matrix3d, Eigen::Vector3d> at(double time, bool is_static) const {
    const double angle_now = is_static ? angle * time : angular_rate * time;
    const Eigen::Vector3d shift = is_static ? Eigen::Vector3d(offset * time) : Eigen::Vector3d(velocity * time);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle_now, axis.normalized()).toRotationMatrix();
    return {R, center - R * center + shift};
  }
};

}  // namespace freeform::geometry
