#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace freeform::geometry {

/// A triangle surface mesh: V is #V x 3 vertex positions (metres), F is #F x 3 vertex indices.
struct TriangleMesh {
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> V;
  Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor> F;
};

/// Reads any triangle or polygon mesh format assimp knows (OBJ, STL, PLY, OFF, glTF, ...),
/// triangulated, with identical vertices welded and all meshes of the file merged.
/// Throws freeform::Error if the file is missing, unreadable, empty or has non-finite coordinates.
TriangleMesh read_triangle_mesh(const std::string& path);

/// Number of undirected edges not shared by exactly two faces (0 for a closed manifold mesh).
long count_open_edges(const TriangleMesh& mesh, long* example_edge_vertex = nullptr);

/// Whether the surface is closed once vertices at equal positions are merged (meshes from files
/// and generators often repeat a vertex per face): every edge then has two triangles.
bool is_closed_surface(const TriangleMesh& mesh);

/// Enclosed volume by the divergence theorem (positive for outward-oriented faces).
double signed_volume(const TriangleMesh& mesh);

}  // namespace freeform::geometry
