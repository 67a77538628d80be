#pragma once
// Points grouped by the cubes of a grid (side `cell`, from the points' lowest corner), for work
// that is the same for all points of a cube: thinning a dense capture, deciding a whole cube
// near or off a surface at once. A sort of cube keys rather than a hash map: parallel and
// deterministic.
#include <cstdint>
#include <utility>
#include <vector>

#include "freeform/core/types.hpp"

namespace freeform::geometry {

class PointCells {
public:
  /// Fails (ok() false) when the grid would have more than 9e18 cubes or cell <= 0.
  PointCells(const Points& points, double cell);
  bool ok() const { return ok_; }
  /// Occupied cubes, in key order.
  size_t cubes() const { return starts_.empty() ? 0 : starts_.size() - 1; }
  /// The points of cube c, increasing: entries [begin(c), end(c)) of point().
  size_t begin(size_t c) const { return starts_[c]; }
  size_t end(size_t c) const { return starts_[c + 1]; }
  long point(size_t entry) const { return sorted_[entry].second; }
  /// The centre of cube c.
  Eigen::Vector3d centre(size_t c) const;

private:
  bool ok_ = false;
  double cell_ = 0;
  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero();
  std::int64_t nx_ = 1, ny_ = 1;
  std::vector<std::pair<std::int64_t, long>> sorted_;  ///< (cube key, point), sorted
  std::vector<size_t> starts_;                         ///< first entry of each cube, then the end
};

}  // namespace freeform::geometry
