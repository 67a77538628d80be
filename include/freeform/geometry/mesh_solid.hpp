#pragma once
#include <memory>

#include "freeform/geometry/solid.hpp"
#include "freeform/geometry/triangle_mesh.hpp"

namespace freeform::geometry {

/// The solid enclosed by a closed triangle mesh. Line crossings come from a CGAL AABB tree of
/// the triangles (exact predicates for which triangles a line meets); inside is decided by
/// parity along each line. Throws freeform::Error when the mesh is open (boundary or
/// non-manifold edges) since parity is then undefined.
std::unique_ptr<Solid> make_mesh_solid(TriangleMesh mesh, const std::string& name);

}  // namespace freeform::geometry
