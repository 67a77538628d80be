#pragma once
// Which points of a point cloud or splat file are the object. A capture is a scene: the user
// names the part to simulate by a crop (regions and indices), and of what the crop keeps, the
// points far from the recovered solid (floaters: the parts the wrap dropped, stray Gaussians)
// are left out. What is left out is written back unchanged in every output frame
// (docs/inputs.md, "Crops and floaters").
#include <string>
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/geometry/region.hpp"
#include "freeform/geometry/triangle_mesh.hpp"

namespace freeform::geometry {

/// 1 for the points inside one of `regions` or listed in `indices`, 0 for the others; every
/// point when both are empty. Throws freeform::Error for an index outside [0, points) (naming
/// the index and `source`) and for a crop that keeps no point.
std::vector<char> crop_mask(const Points& points, const std::vector<Region>& regions, const std::vector<long>& indices,
                            const std::string& source);

/// 1 for the points inside the closed outward surface `boundary` or within `distance` of it.
/// Inside is the parity of the surface's crossings along x; both queries run on a CGAL AABB
/// tree of the triangles. The points are grouped in cubes of side distance / 4, and a cube wholly
/// near the surface or wholly off it is decided once for all its points.
/// With `only`, the points where it is 0 are not queried (and get 0).
std::vector<char> near_solid_mask(const Points& points, const TriangleMesh& boundary, double distance,
                                  const std::vector<char>* only = nullptr);

/// The indices where `mask` is 1.
std::vector<int> indices_of(const std::vector<char>& mask);

}  // namespace freeform::geometry
