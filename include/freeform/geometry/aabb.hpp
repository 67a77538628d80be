#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <limits>

namespace freeform::geometry {

/// Axis-aligned bounding box [lo, hi] in metres.
struct AABB {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());

  void extend(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  bool empty() const { return (hi.array() < lo.array()).any(); }
  Eigen::Vector3d extent() const { return hi - lo; }
  /// Longest side: the length scale every default of FreeForm is relative to.
  double longest_side() const { return extent().maxCoeff(); }
};

}  // namespace freeform::geometry
