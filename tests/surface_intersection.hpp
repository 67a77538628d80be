#pragma once
// The exact check of the contact tests: do two triangle surfaces intersect? CGAL's
// triangle-triangle predicate (exact predicates), after a box test per pair.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/intersections.h>

#include "freeform/geometry/triangle_mesh.hpp"

namespace fft {

/// The number of pairs (triangle of a, triangle of b) that intersect, touching included.
inline long intersecting_triangle_pairs(const freeform::geometry::TriangleMesh& a, const freeform::geometry::TriangleMesh& b) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  auto triangle = [](const freeform::geometry::TriangleMesh& m, long t) {
    auto p = [&](int k) { return K::Point_3(m.V(m.F(t, k), 0), m.V(m.F(t, k), 1), m.V(m.F(t, k), 2)); };
    return K::Triangle_3(p(0), p(1), p(2));
  };
  auto box = [](const freeform::geometry::TriangleMesh& m, long t) {
    Eigen::Vector3d lo = m.V.row(m.F(t, 0)).transpose(), hi = lo;
    for (int k = 1; k < 3; ++k) {
      lo = lo.cwiseMin(m.V.row(m.F(t, k)).transpose());
      hi = hi.cwiseMax(m.V.row(m.F(t, k)).transpose());
    }
    return std::pair{lo, hi};
  };
  long count = 0;
  for (long s = 0; s < a.F.rows(); ++s) {
    const auto [alo, ahi] = box(a, s);
    for (long t = 0; t < b.F.rows(); ++t) {
      const auto [blo, bhi] = box(b, t);
      if ((ahi.array() < blo.array()).any() || (bhi.array() < alo.array()).any()) continue;
      if (CGAL::do_intersect(triangle(a, s), triangle(b, t))) ++count;
    }
  }
  return count;
}

}  // namespace fft
