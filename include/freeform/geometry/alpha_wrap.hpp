#pragma once
// Watertight, manifold wraps of anything with CGAL's 3D alpha wrapping (Portaneri et al. 2022):
// the wrap stays outside the input by `offset` and cannot enter cavities narrower than `alpha`,
// so triangle soups, meshes with holes or self-intersections, overlapping parts and point
// sets all become a closed surface that tells inside from outside.
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/geometry/triangle_mesh.hpp"

namespace freeform::geometry {

/// The wrap of a point set; points closer than `offset` are taken one per cell of that size
/// first (one_point_per_cell).
TriangleMesh alpha_wrap_points(const Points& points, double alpha, double offset);
TriangleMesh alpha_wrap_triangles(const TriangleMesh& soup, double alpha, double offset);

/// The increasing indices of the first point in each occupied cube of side `cell` (all points
/// when cell <= 0).
std::vector<long> one_point_per_cell(const Points& points, double cell);

/// Removes the connected components whose enclosed volume is below `fraction` of the largest
/// (isolated wraps of outliers or floaters); returns how many were removed.
long drop_small_components(TriangleMesh& mesh, double fraction);

}  // namespace freeform::geometry
