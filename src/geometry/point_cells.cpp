// Points grouped by grid cubes (include/freeform/geometry/point_cells.hpp).
#include "freeform/geometry/point_cells.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <cmath>

namespace freeform::geometry {

PointCells::PointCells(const Points& points, double cell) : cell_(cell) {
  const long n = points.rows();
  if (n == 0 || !(cell > 0)) return;
  lo_ = points.colwise().minCoeff().transpose();
  const Eigen::Array3d dims = ((points.colwise().maxCoeff().transpose() - lo_).array() / cell).floor() + 1.0;
  if (!(dims.prod() < 9e18)) return;
  ok_ = true;
  nx_ = std::int64_t(dims(0));
  ny_ = std::int64_t(dims(1));
  sorted_.resize(size_t(n));
  tbb::parallel_for(0L, n, [&](long i) {
    const Eigen::Array3d c = ((points.row(i).transpose() - lo_).array() / cell).floor();
    sorted_[size_t(i)] = {std::int64_t(c(0)) + nx_ * (std::int64_t(c(1)) + ny_ * std::int64_t(c(2))), i};
  });
  tbb::parallel_sort(sorted_.begin(), sorted_.end());  // by cube, then by point
  for (size_t k = 0; k < sorted_.size(); ++k)
    if (k == 0 || sorted_[k].first != sorted_[k - 1].first) starts_.push_back(k);
  starts_.push_back(sorted_.size());
}

Eigen::Vector3d PointCells::centre(size_t c) const {
  const std::int64_t key = sorted_[starts_[c]].first;
  const Eigen::Vector3d index(double(key % nx_), double((key / nx_) % ny_), double(key / (nx_ * ny_)));
  return lo_ + cell_ * (index + Eigen::Vector3d::Constant(0.5));
}

}  // namespace freeform::geometry
