#pragma once
// Regions of material, shared by build configs (material overrides, held and driven regions)
// and scenes: a box, a sphere or a half-space. Each gives a point-membership test, the
// Euclidean distance from outside (0 inside) with its gradient, and the intervals where a line
// parallel to x crosses it (for the quadrature's exact cut along x).
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace freeform::geometry {

struct Region {
  enum class Kind { Box, Sphere, HalfSpace };
  Kind kind = Kind::Box;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  ///< Box: min corner. Sphere: centre. HalfSpace: unit normal n.
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  ///< Box: max corner.
  double scalar = 0;                            ///< Sphere: radius. HalfSpace: offset d (region is n.X <= d).

  static Region box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) { return {Kind::Box, lo, hi, 0}; }
  static Region sphere(const Eigen::Vector3d& c, double r) { return {Kind::Sphere, c, Eigen::Vector3d::Zero(), r}; }
  /// The half-space {X : n.X <= d}; n is normalised here.
  static Region half_space(const Eigen::Vector3d& n, double d) {
    const double len = n.norm();
    return {Kind::HalfSpace, n / len, Eigen::Vector3d::Zero(), d / len};
  }

  bool contains(const Eigen::Vector3d& x) const { return signed_distance(x) <= 0.0; }

  /// Signed distance: negative inside (exact for sphere and half-space, exact outside a box).
  double signed_distance(const Eigen::Vector3d& x) const {
    switch (kind) {
      case Kind::Box: {
        const Eigen::Vector3d c = 0.5 * (a + b), h = 0.5 * (b - a);
        const Eigen::Vector3d q = (x - c).cwiseAbs() - h;
        return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
      }
      case Kind::Sphere: return (x - a).norm() - scalar;
      case Kind::HalfSpace: return a.dot(x) - scalar;
    }
    return 0;
  }
  /// Distance from outside, 0 inside.
  double distance(const Eigen::Vector3d& x) const { return std::max(signed_distance(x), 0.0); }

  /// Gradient of distance() (zero inside).
  Eigen::Vector3d distance_gradient(const Eigen::Vector3d& x) const {
    switch (kind) {
      case Kind::Box: {
        const Eigen::Vector3d nearest = x.cwiseMax(a).cwiseMin(b);
        const Eigen::Vector3d d = x - nearest;
        const double n = d.norm();
        return n > 0 ? Eigen::Vector3d(d / n) : Eigen::Vector3d::Zero();
      }
      case Kind::Sphere: {
        const Eigen::Vector3d d = x - a;
        const double n = d.norm();
        return n > scalar ? Eigen::Vector3d(d / n) : Eigen::Vector3d::Zero();
      }
      case Kind::HalfSpace: return signed_distance(x) > 0 ? a : Eigen::Vector3d::Zero();
    }
    return Eigen::Vector3d::Zero();
  }

  /// The x-interval where the line {(t, y, z)} lies inside the region; empty (lo > hi) if none.
  std::pair<double, double> line_interval(double y, double z) const {
    constexpr double inf = 1e300;
    switch (kind) {
      case Kind::Box:
        if (y < a.y() || y > b.y() || z < a.z() || z > b.z()) return {1, -1};
        return {a.x(), b.x()};
      case Kind::Sphere: {
        const double r2 = scalar * scalar - (y - a.y()) * (y - a.y()) - (z - a.z()) * (z - a.z());
        if (r2 < 0) return {1, -1};
        const double h = std::sqrt(r2);
        return {a.x() - h, a.x() + h};
      }
      case Kind::HalfSpace: {
        // n.x t + n.y y + n.z z <= d
        const double rest = scalar - a.y() * y - a.z() * z;
        if (std::abs(a.x()) < 1e-15) return rest >= 0 ? std::pair{-inf, inf} : std::pair{1.0, -1.0};
        const double t = rest / a.x();
        return a.x() > 0 ? std::pair{-inf, t} : std::pair{t, inf};
      }
    }
    return {1, -1};
  }

  std::string describe() const;
};

inline std::string Region::describe() const {
  auto v = [](const Eigen::Vector3d& p) {
    return "[" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " + std::to_string(p.z()) + "]";
  };
  switch (kind) {
    case Kind::Box: return "box min " + v(a) + " max " + v(b);
    case Kind::Sphere: return "sphere centre " + v(a) + " radius " + std::to_string(scalar);
    case Kind::HalfSpace: return "half-space normal " + v(a) + " offset " + std::to_string(scalar);
  }
  return "region";
}

/// Distance to the union of regions (infinity when there are none).
inline double distance_to_union(const std::vector<Region>& regions, const Eigen::Vector3d& x,
                                Eigen::Vector3d* gradient = nullptr) {
  double best = std::numeric_limits<double>::infinity();
  for (const Region& r : regions) {
    const double d = r.distance(x);
    if (d < best) {
      best = d;
      if (gradient) *gradient = r.distance_gradient(x);
    }
  }
  if (gradient && regions.empty()) gradient->setZero();
  return best;
}

}  // namespace freeform::geometry
