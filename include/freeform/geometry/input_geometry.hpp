#pragma once
// Whatever a user has: a mesh (closed or not), a point cloud, or a Gaussian splat file, read
// once, with a change of units applied. The kind comes from the file, not from the user.
#include <string>

#include "freeform/geometry/gaussian_splats.hpp"
#include "freeform/geometry/input_kind.hpp"
#include "freeform/geometry/point_cloud.hpp"
#include "freeform/geometry/triangle_mesh.hpp"

namespace freeform::geometry {


struct InputGeometry {
  InputKind kind = InputKind::Mesh;
  std::string path;
  TriangleMesh mesh;        ///< kind Mesh
  PointCloud cloud;         ///< kind PointCloud
  GaussianSplats splats;    ///< kind Splats
  /// The points that carry the geometry: mesh vertices, cloud points or splat centres.
  const Points& points() const;
};

/// .xyz/.pts/.txt: point cloud; .ply: splats if it has the 3DGS properties, a mesh if it has
/// faces, a point cloud otherwise; anything else: a mesh through assimp.
InputKind classify_input(const std::string& path);

/// Reads the file and multiplies every length by `scale` (e.g. 0.001 for millimetres).
InputGeometry read_input_geometry(const std::string& path, double scale = 1.0);

}  // namespace freeform::geometry
