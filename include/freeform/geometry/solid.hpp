#pragma once
// A solid is anything the quadrature can integrate over. It only has to answer where a line
// parallel to x enters and leaves it: the grid quadrature integrates exactly along x and by
// the midpoint rule across (quadrature/grid_quadrature.hpp), so a primitive and a closed mesh
// go through the same code.
#include <memory>
#include <vector>

#include "freeform/geometry/aabb.hpp"

namespace freeform::geometry {

class Solid {
public:
  virtual ~Solid() = default;
  virtual AABB bounds() const = 0;
  /// Sorted x-coordinates where the line {(t, y, z)} crosses the boundary; consecutive pairs
  /// bound the inside intervals. An implementation must return an even count.
  virtual void line_crossings(double y, double z, std::vector<double>& xs) const = 0;
  /// The solid's own enclosed volume (exact for primitives, divergence theorem for meshes).
  virtual double enclosed_volume() const = 0;
  virtual std::string describe() const = 0;
};

/// The box primitive [lo, hi].
class BoxSolid final : public Solid {
public:
  BoxSolid(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) { box_.lo = lo; box_.hi = hi; }
  AABB bounds() const override { return box_; }
  void line_crossings(double y, double z, std::vector<double>& xs) const override {
    xs.clear();
    if (y < box_.lo.y() || y > box_.hi.y() || z < box_.lo.z() || z > box_.hi.z()) return;
    xs = {box_.lo.x(), box_.hi.x()};
  }
  double enclosed_volume() const override { return box_.extent().prod(); }
  std::string describe() const override { return "box primitive"; }

private:
  AABB box_;
};

}  // namespace freeform::geometry
