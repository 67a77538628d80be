// Crops and floaters (include/freeform/geometry/object_selection.hpp).
#include "freeform/geometry/object_selection.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "freeform/core/error.hpp"
#include "freeform/geometry/mesh_solid.hpp"
#include "freeform/geometry/point_cells.hpp"

namespace freeform::geometry {

std::vector<char> crop_mask(const Points& points, const std::vector<Region>& regions, const std::vector<long>& indices,
                            const std::string& source) {
  const long n = points.rows();
  if (regions.empty() && indices.empty()) return std::vector<char>(size_t(n), 1);
  std::vector<char> keep(size_t(n), 0);
  for (size_t k = 0; k < indices.size(); ++k) {
    const long i = indices[k];
    require(i >= 0 && i < n, "crop.indices[" + std::to_string(k) + "] = " + std::to_string(i) + " is not a point of '" + source +
                                 "', which has " + std::to_string(n) + " (indices count from 0)");
    keep[size_t(i)] = 1;
  }
  if (!regions.empty())
    tbb::parallel_for(0L, n, [&](long i) {
      const Eigen::Vector3d x = points.row(i).transpose();
      for (const Region& r : regions)
        if (r.contains(x)) {
          keep[size_t(i)] = 1;
          break;
        }
    });
  require(std::find(keep.begin(), keep.end(), char(1)) != keep.end(),
          "the crop keeps no point of '" + source + "': check crop.regions (in the input's units after input_scale) and crop.indices");
  return keep;
}

std::vector<char> near_solid_mask(const Points& points, const TriangleMesh& boundary, double distance,
                                  const std::vector<char>* only) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Triangle = Kernel::Triangle_3;
  using Primitive = CGAL::AABB_triangle_primitive<Kernel, std::vector<Triangle>::const_iterator>;
  using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
  std::vector<Triangle> triangles;
  triangles.reserve(size_t(boundary.F.rows()));
  for (long f = 0; f < boundary.F.rows(); ++f) {
    auto p = [&](int c) {
      const auto r = boundary.V.row(boundary.F(f, c));
      return Kernel::Point_3(r(0), r(1), r(2));
    };
    triangles.emplace_back(p(0), p(1), p(2));
  }
  Tree tree(triangles.cbegin(), triangles.cend());
  tree.accelerate_distance_queries();  // built here: the lazy build is not thread-safe
  const auto solid = make_mesh_solid(boundary, "the recovered volume");
  auto inside = [&](const Eigen::Vector3d& x) {  // odd crossings below x along the line
    std::vector<double> xs;
    solid->line_crossings(x.y(), x.z(), xs);
    return (std::lower_bound(xs.begin(), xs.end(), x.x()) - xs.begin()) % 2 == 1;
  };
  auto exact = [&](const Eigen::Vector3d& x) {
    return tree.squared_distance(Kernel::Point_3(x.x(), x.y(), x.z())) <= distance * distance || inside(x);
  };
  const long n = points.rows();
  std::vector<char> near(size_t(n), 0);
  if (n == 0) return near;
  // Captures hold millions of points, hundreds to a cube of side distance / 4: a cube whose
  // centre is within distance - r of the surface (r its half-diagonal) is near everywhere, one
  // farther than distance + r does not touch the surface and is inside or outside as its
  // centre is; only the points of the cubes between are queried one by one.
  const PointCells cells(points, distance / 4);
  if (!cells.ok()) {  // no useful cells (distance 0): every point on its own
    tbb::parallel_for(0L, n, [&](long i) {
      if (!only || (*only)[size_t(i)]) near[size_t(i)] = exact(points.row(i).transpose());
    });
    return near;
  }
  const double r = 0.5 * std::sqrt(3.0) * distance / 4;  // a cube's half-diagonal
  tbb::parallel_for(size_t(0), cells.cubes(), [&](size_t c) {
    const Eigen::Vector3d centre = cells.centre(c);
    const double to_surface = std::sqrt(tree.squared_distance(Kernel::Point_3(centre.x(), centre.y(), centre.z())));
    const int whole = to_surface + r <= distance ? 1 : to_surface - r > distance ? (inside(centre) ? 1 : 0) : -1;
    for (size_t k = cells.begin(c); k < cells.end(c); ++k) {
      const long i = cells.point(k);
      if (only && !(*only)[size_t(i)]) continue;
      near[size_t(i)] = whole >= 0 ? char(whole) : char(exact(points.row(i).transpose()));
    }
  });
  return near;
}

std::vector<int> indices_of(const std::vector<char>& mask) {
  std::vector<int> out;
  for (size_t i = 0; i < mask.size(); ++i)
    if (mask[i]) out.push_back(int(i));
  return out;
}

}  // namespace freeform::geometry
