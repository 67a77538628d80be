#pragma once
// A PLY file kept as it was read: every element, every property with its type, ASCII or
// binary of either byte order. Point clouds and Gaussian splats are written back through this
// so that a deformed file has exactly the input's property names, types and order (what splat
// viewers rely on). Hand-written because Debian packages no PLY library that keeps a layout:
// CGAL's writer stores points in the kernel's number type and assimp reads only meshes
// (docs/design.md, "Hand-written parts").
#include <string>
#include <vector>

namespace freeform::formats {

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };
enum class PlyFormat { Ascii, BinaryLittleEndian, BinaryBigEndian };

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::Float32;        ///< the value type (of the items, for a list)
  bool is_list = false;
  PlyType count_type = PlyType::UInt8;    ///< a list's length type
};

/// One element (e.g. "vertex") with its values. Every value is held as a double, which
/// represents all PLY types exactly, so writing back reproduces the input bytes.
struct PlyElement {
  std::string name;
  long count = 0;
  std::vector<PlyProperty> properties;
  std::vector<std::vector<double>> values;       ///< scalar property p: values[p][row]
  std::vector<std::vector<long>> list_offsets;   ///< list property p: items of row r are
  std::vector<std::vector<double>> list_items;   ///<   list_items[p][offsets[r] .. offsets[r+1])

  /// Index of the property `name`, or -1.
  int find(const std::string& name) const;
  /// Scalar column `name`; throws freeform::Error naming `source` when it is missing or a list.
  const std::vector<double>& column(const std::string& name, const std::string& source) const;
  std::vector<double>& column(const std::string& name, const std::string& source);
};

struct PlyFile {
  PlyFormat format = PlyFormat::BinaryLittleEndian;
  std::vector<std::string> header_lines;  ///< comment and obj_info lines, kept verbatim
  std::vector<PlyElement> elements;

  const PlyElement* find(const std::string& name) const;
  PlyElement* find(const std::string& name);
};

/// Reads a whole PLY file. Throws freeform::Error (what is wrong, where: line or element and
/// row) for a missing or empty file, a malformed or inconsistent header, a truncated body or a
/// count the file cannot hold.
PlyFile read_ply_file(const std::string& path);
/// Reads only the header (elements and properties, no values).
PlyFile read_ply_header(const std::string& path);
/// Writes `ply` in its own format under a temporary name, renamed when complete.
void write_ply_file(const std::string& path, const PlyFile& ply);

const char* ply_type_name(PlyType type);

}  // namespace freeform::formats
