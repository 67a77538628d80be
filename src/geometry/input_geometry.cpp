// Reading any supported input (include/freeform/geometry/input_geometry.hpp).
#include "freeform/geometry/input_geometry.hpp"

#include <cmath>
#include <filesystem>

#include "freeform/core/error.hpp"
#include "freeform/core/path.hpp"

namespace freeform::geometry {

const Points& InputGeometry::points() const {
  static const Points none(0, 3);
  switch (kind) {
    case InputKind::Mesh: return mesh.V;
    case InputKind::PointCloud: return cloud.positions;
    case InputKind::Splats: return splats.centres;
    case InputKind::Box: break;
  }
  return none;
}

InputKind classify_input(const std::string& path) {
  if (is_point_text_file(path)) return InputKind::PointCloud;
  if (lowercase_extension(path) != ".ply") return InputKind::Mesh;
  const formats::PlyFile header = formats::read_ply_header(path);
  if (is_splat_layout(header)) return InputKind::Splats;
  const formats::PlyElement* faces = header.find("face");
  return faces && faces->count > 0 ? InputKind::Mesh : InputKind::PointCloud;
}

InputGeometry read_input_geometry(const std::string& path, double scale) {
  require(std::isfinite(scale) && scale > 0, "input_scale must be a positive number (got " + std::to_string(scale) + ")");
  InputGeometry g;
  g.path = path;
  g.kind = classify_input(path);
  switch (g.kind) {
    case InputKind::Mesh:
      g.mesh = read_triangle_mesh(path);
      g.mesh.V *= scale;
      break;
    case InputKind::PointCloud:
      g.cloud = read_point_cloud(path);
      scale_point_cloud(g.cloud, scale);
      break;
    case InputKind::Splats:
      g.splats = read_splats(path);
      scale_splats(g.splats, scale);
      break;
  }
  return g;
}

}  // namespace freeform::geometry
