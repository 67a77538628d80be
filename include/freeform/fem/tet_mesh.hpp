#pragma once
// Tetrahedral meshes for the full-order FEM reference (docs/fem.md): linear tets as produced by
// a mesher, and their quadratic (10-node) elevation with mid-edge nodes on straight edges.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/geometry/triangle_mesh.hpp"

namespace freeform::fem {

using Tets = Eigen::Matrix<long, Eigen::Dynamic, 4, Eigen::RowMajor>;
using Tets10 = Eigen::Matrix<long, Eigen::Dynamic, 10, Eigen::RowMajor>;

struct TetMesh {
  Points vertices;  ///< N x 3
  Tets tets;        ///< T x 4, positively oriented
};

/// Quadratic tets: corner nodes 0-3, then mid-edge nodes on edges (0,1), (1,2), (0,2), (0,3),
/// (1,3), (2,3) -- VTK_QUADRATIC_TETRA's order, so the mesh can be written as VTU as is.
struct QuadraticTetMesh {
  Points nodes;
  Tets10 elements;
};

inline constexpr int kTetEdges[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};

/// Signed volume of tet (a, b, c, d).
inline double tet_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return (b - a).dot((c - a).cross(d - a)) / 6.0;
}

/// The box split along the given planes (sorted coordinates per axis), each cell into six tets
/// around its main diagonal (Kuhn's split, conforming across cells). Planes let a mesh put
/// nodes exactly on region boundaries (the beam's x = 0.1 and x = 4.9).
TetMesh structured_box_mesh(const std::vector<double>& xs, const std::vector<double>& ys, const std::vector<double>& zs);

/// Planes from lo to hi at spacing <= h, with every coordinate of `required` inside (lo, hi)
/// added as a plane; segments between required planes are split uniformly.
std::vector<double> planes_with(double lo, double hi, double h, std::vector<double> required);

/// Adds mid-edge nodes (shared between neighbouring tets).
QuadraticTetMesh elevate_to_quadratic(const TetMesh& mesh);

/// Tetrahedral mesh of the inside of a closed triangle mesh by CGAL's 3D mesh generation, with
/// cells no larger than `cell_size` and boundary facets within `approximation` of the surface.
TetMesh mesh_closed_surface(const geometry::TriangleMesh& surface, double cell_size, double approximation);

double total_volume(const TetMesh& mesh);

}  // namespace freeform::fem
