// Crops and floaters (include/freeform/geometry/object_selection.hpp).
#include "freeform/geometry/object_selection.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <tbb/parallel_for.h>

#include <algorithm>

#include "freeform/core/error.hpp"
#include "freeform/geometry/mesh_solid.hpp"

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

std::vector<char> near_solid_mask(const Points& points, const TriangleMesh& boundary, double distance) {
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
  const double d2 = distance * distance;
  std::vector<char> near(size_t(points.rows()), 0);
  tbb::parallel_for(0L, points.rows(), [&](long i) {
    const Kernel::Point_3 q(points(i, 0), points(i, 1), points(i, 2));
    if (tree.squared_distance(q) <= d2) {
      near[size_t(i)] = 1;
      return;
    }
    // farther than `distance` from the surface: near only if inside (odd crossings below x)
    std::vector<double> xs;
    solid->line_crossings(points(i, 1), points(i, 2), xs);
    const long below = std::lower_bound(xs.begin(), xs.end(), points(i, 0)) - xs.begin();
    near[size_t(i)] = char(below % 2);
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
