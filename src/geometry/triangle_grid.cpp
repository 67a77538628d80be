// The uniform grid of include/freeform/geometry/triangle_grid.hpp, stored compressed (one
// offset per cell into one array of triangle ids) so that a rebuild allocates two arrays.
#include "freeform/geometry/triangle_grid.hpp"

#include <algorithm>
#include <cmath>

namespace freeform::geometry {

TriangleGrid::Boxes TriangleGrid::boxes_of(const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& V,
                                           const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>& F) {
  Boxes boxes(F.rows(), 6);
  for (long t = 0; t < F.rows(); ++t) {
    Eigen::Vector3d a = V.row(F(t, 0)).transpose(), b = a;
    for (int k = 1; k < 3; ++k) {
      a = a.cwiseMin(V.row(F(t, k)).transpose());
      b = b.cwiseMax(V.row(F(t, k)).transpose());
    }
    boxes.row(t) << a.transpose(), b.transpose();
  }
  return boxes;
}

TriangleGrid::TriangleGrid(const Boxes& boxes) {
  triangles_ = boxes.rows();
  if (triangles_ == 0) return;
  lo_ = boxes.leftCols<3>().colwise().minCoeff().transpose();
  hi_ = boxes.rightCols<3>().colwise().maxCoeff().transpose();
  std::vector<double> extent(static_cast<size_t>(triangles_));
  for (long t = 0; t < triangles_; ++t) extent[size_t(t)] = (boxes.row(t).tail<3>() - boxes.row(t).head<3>()).maxCoeff();
  std::nth_element(extent.begin(), extent.begin() + long(extent.size() / 2), extent.end());
  const double diagonal = (hi_ - lo_).norm();
  cell_ = std::max({extent[extent.size() / 2], diagonal / 64, 1e-9 * std::max(diagonal, 1.0)});
  // at most about two cells per triangle: a surface fills a thin shell of its box, and the
  // grids of moving bodies are rebuilt every evaluation, where clearing and summing millions of
  // empty cells (a 1 m object with 1 cm triangles) took a third of a contact scene's time
  auto size_dims = [&] {
    for (int d = 0; d < 3; ++d) dims_(d) = std::max(1, int(std::ceil((hi_(d) - lo_(d)) / cell_)));
  };
  size_dims();
  while (double(dims_(0)) * dims_(1) * dims_(2) > 2.0 * double(triangles_) + 64) {
    cell_ *= 1.25;
    size_dims();
  }
  // two passes: count per cell, then fill
  start_.assign(size_t(dims_.prod()) + 1, 0);
  auto for_cells = [&](long t, auto&& visit) {
    const Eigen::Vector3i ca = cell_of(boxes.row(t).head<3>().transpose()), cb = cell_of(boxes.row(t).tail<3>().transpose());
    for (int x = ca(0); x <= cb(0); ++x)
      for (int y = ca(1); y <= cb(1); ++y)
        for (int z = ca(2); z <= cb(2); ++z) visit((x * dims_(1) + y) * dims_(2) + z);
  };
  for (long t = 0; t < triangles_; ++t) for_cells(t, [&](int c) { ++start_[size_t(c) + 1]; });
  for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
  items_.resize(size_t(start_.back()));
  std::vector<int> fill(start_.begin(), start_.end() - 1);
  for (long t = 0; t < triangles_; ++t) for_cells(t, [&](int c) { items_[size_t(fill[size_t(c)]++)] = int(t); });
  stamp_.assign(size_t(triangles_), -1);
}

Eigen::Vector3i TriangleGrid::cell_of(const Eigen::Vector3d& q) const {
  Eigen::Vector3i c;
  for (int d = 0; d < 3; ++d) c(d) = std::clamp(int(std::floor((q(d) - lo_(d)) / cell_)), 0, dims_(d) - 1);
  return c;
}

void TriangleGrid::candidates(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double margin, std::vector<int>& out) const {
  out.clear();
  if (triangles_ == 0) return;
  const Eigen::Vector3d qa = a.array() - margin, qb = b.array() + margin;
  if ((qb.array() < lo_.array()).any() || (qa.array() > hi_.array()).any()) return;
  const Eigen::Vector3i ca = cell_of(qa), cb = cell_of(qb);
  ++query_;
  for (int x = ca(0); x <= cb(0); ++x)
    for (int y = ca(1); y <= cb(1); ++y)
      for (int z = ca(2); z <= cb(2); ++z) {
        const int c = (x * dims_(1) + y) * dims_(2) + z;
        for (int k = start_[size_t(c)]; k < start_[size_t(c) + 1]; ++k) {
          const int t = items_[size_t(k)];
          if (stamp_[size_t(t)] != query_) {
            stamp_[size_t(t)] = query_;
            out.push_back(t);
          }
        }
      }
}

}  // namespace freeform::geometry
