#pragma once
// A uniform grid over the boxes of a set of triangles, the broad phase of the contact terms
// (sim/terms/): a query box visits the cells it meets and returns each triangle found there
// once. Cells are about a triangle's size (the median box extent), at most 64 per side and
// about two per triangle, so a query near a surface visits a few cells and a few triangles; a
// huge triangle (a floor) sits in every cell it covers. A uniform grid rather than a tree: contact surfaces are meshes of
// similar triangles, rebuilt every evaluation for moving bodies, which a grid does in one pass.
#include <Eigen/Core>

#include <vector>

namespace freeform::geometry {

class TriangleGrid {
public:
  using Boxes = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;  ///< per triangle: lo (3), hi (3)

  /// The boxes of triangles F over vertices V.
  static Boxes boxes_of(const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& V,
                        const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>& F);

  TriangleGrid() = default;
  explicit TriangleGrid(const Boxes& boxes);

  /// The triangles whose cells meet the box [a - margin, b + margin] (empty outside the grid).
  void candidates(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double margin, std::vector<int>& out) const;
  /// The box of all triangles.
  const Eigen::Vector3d& lo() const { return lo_; }
  const Eigen::Vector3d& hi() const { return hi_; }
  long size() const { return triangles_; }

private:
  Eigen::Vector3i cell_of(const Eigen::Vector3d& q) const;

  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero(), hi_ = -Eigen::Vector3d::Ones();
  double cell_ = 1;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Ones();
  long triangles_ = 0;
  std::vector<int> start_, items_;    // cell c holds items_[start_[c] .. start_[c + 1])
  mutable std::vector<int> stamp_;    // per triangle: the query that last saw it
  mutable int query_ = 0;
};

}  // namespace freeform::geometry
