#pragma once
// Point clouds as users have them: PLY (ASCII or binary, float or double, any extra
// properties such as colours) and plain-text XYZ (3 columns, or 6 with normals).
#include <string>

#include "freeform/core/types.hpp"
#include "freeform/formats/ply_file.hpp"

namespace freeform::geometry {

struct PointCloud {
  Points positions;                 ///< N x 3
  Points normals;                   ///< N x 3, or 0 rows when the file has none
  bool text_format = false;         ///< read from XYZ text (written back as XYZ)
  formats::PlyFile layout;               ///< the PLY it came from, for writing back in its layout
};

/// True for the plain-text point formats (.xyz, .pts, .txt, .xyzn).
bool is_point_text_file(const std::string& path);

/// Reads a point cloud (.ply without faces, or .xyz / .pts / .txt). Throws freeform::Error for
/// empty or truncated files, rows with the wrong column count, and NaN or Inf coordinates (the
/// message gives the row).
PointCloud read_point_cloud(const std::string& path);
/// A point cloud from an already-read PLY (its "vertex" element).
PointCloud point_cloud_from_ply(formats::PlyFile ply, const std::string& source);

/// Multiplies positions by `scale` (normals are unchanged).
void scale_point_cloud(PointCloud& cloud, double scale);

/// Writes `cloud` with new positions (and normals when it has them) in the layout it was read
/// in: the PLY's own properties and types, or XYZ text. Other properties are kept.
void write_point_cloud(const std::string& path, const PointCloud& cloud, const Points& positions,
                       const Points& normals);

}  // namespace freeform::geometry
