#pragma once
// The exact check of the contact tests: do two triangle surfaces intersect? CGAL's
// triangle-triangle predicate (exact predicates) on the pairs whose boxes meet (found with the
// library's triangle grid, a broad phase only: every pair it could miss has disjoint boxes).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/intersections.h>

#include "freeform/geometry/triangle_grid.hpp"
#include "freeform/geometry/triangle_mesh.hpp"

namespace fft {

/// The number of pairs (triangle of a, triangle of b) that intersect, touching included.
inline long intersecting_triangle_pairs(const freeform::geometry::TriangleMesh& a, const freeform::geometry::TriangleMesh& b) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  auto triangle = [](const freeform::geometry::TriangleMesh& m, long t) {
    auto p = [&](int k) { return K::Point_3(m.V(m.F(t, k), 0), m.V(m.F(t, k), 1), m.V(m.F(t, k), 2)); };
    return K::Triangle_3(p(0), p(1), p(2));
  };
  using freeform::geometry::TriangleGrid;
  const TriangleGrid::Boxes boxes_a = TriangleGrid::boxes_of(a.V, a.F), boxes_b = TriangleGrid::boxes_of(b.V, b.F);
  const TriangleGrid grid(boxes_b);
  std::vector<int> near;
  long count = 0;
  for (long s = 0; s < a.F.rows(); ++s) {
    const Eigen::Vector3d lo = boxes_a.row(s).head<3>().transpose(), hi = boxes_a.row(s).tail<3>().transpose();
    grid.candidates(lo, hi, 0, near);
    for (int t : near) {
      if ((hi.array() < boxes_b.row(t).head<3>().transpose().array()).any() ||
          (boxes_b.row(t).tail<3>().transpose().array() < lo.array()).any())
        continue;
      if (CGAL::do_intersect(triangle(a, s), triangle(b, t))) ++count;
    }
  }
  return count;
}

}  // namespace fft
