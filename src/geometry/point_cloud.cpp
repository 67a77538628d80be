// Point cloud input and output (include/freeform/geometry/point_cloud.hpp).
#include "freeform/geometry/point_cloud.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "freeform/core/error.hpp"
#include "freeform/core/path.hpp"
#include "freeform/formats/atomic_file.hpp"

namespace freeform::geometry {

bool is_point_text_file(const std::string& path) {
  const std::string e = lowercase_extension(path);
  return e == ".xyz" || e == ".pts" || e == ".txt" || e == ".xyzn";
}

namespace {

PointCloud read_xyz(const std::string& path) {
  namespace fs = std::filesystem;
  require(fs::exists(path), "input file '" + path + "' does not exist");
  std::ifstream in(path);
  require(in.good(), "input file '" + path + "' cannot be opened for reading");
  std::vector<double> values;
  std::string line;
  long line_no = 0, columns = -1, rows = 0;
  std::vector<double> row;
  while (std::getline(in, line)) {
    ++line_no;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream words(line);
    row.clear();
    std::string w;
    while (words >> w) {
      char* stop = nullptr;
      const double v = std::strtod(w.c_str(), &stop);
      require(stop == w.c_str() + w.size(),
              "point file '" + path + "' line " + std::to_string(line_no) + ": '" + w + "' is not a number");
      row.push_back(v);
    }
    if (row.empty()) continue;
    if (columns < 0) {
      columns = long(row.size());
      require(columns == 3 || columns == 6,
              "point file '" + path + "' line " + std::to_string(line_no) + " has " + std::to_string(columns) +
                  " columns; expected 3 (x y z) or 6 (x y z nx ny nz)");
    }
    require(long(row.size()) == columns, "point file '" + path + "' line " + std::to_string(line_no) + " has " +
                                             std::to_string(row.size()) + " columns but earlier lines have " +
                                             std::to_string(columns));
    for (int d = 0; d < columns; ++d)
      require(std::isfinite(row[size_t(d)]),
              "point file '" + path + "' line " + std::to_string(line_no) + " has a NaN or Inf value");
    values.insert(values.end(), row.begin(), row.end());
    ++rows;
  }
  require(rows > 0, "point file '" + path + "' has no points (empty, or only comments)");
  PointCloud c;
  c.text_format = true;
  c.positions.resize(rows, 3);
  if (columns == 6) c.normals.resize(rows, 3);
  for (long r = 0; r < rows; ++r)
    for (int d = 0; d < 3; ++d) {
      c.positions(r, d) = values[size_t(r * columns + d)];
      if (columns == 6) c.normals(r, d) = values[size_t(r * columns + 3 + d)];
    }
  return c;
}
}  // namespace

PointCloud point_cloud_from_ply(formats::PlyFile ply, const std::string& source) {
  const formats::PlyElement* v = ply.find("vertex");
  require(v != nullptr, "PLY file '" + source + "' has no 'vertex' element");
  require(v->count > 0, "PLY file '" + source + "' has no vertices");
  const auto& x = v->column("x", source);
  const auto& y = v->column("y", source);
  const auto& z = v->column("z", source);
  PointCloud c;
  c.positions.resize(v->count, 3);
  for (long r = 0; r < v->count; ++r) {
    c.positions.row(r) << x[size_t(r)], y[size_t(r)], z[size_t(r)];
    require(c.positions.row(r).allFinite(),
            "PLY file '" + source + "': vertex " + std::to_string(r) + " has a NaN or Inf coordinate");
  }
  if (v->find("nx") >= 0 && v->find("ny") >= 0 && v->find("nz") >= 0) {
    const auto& nx = v->column("nx", source);
    const auto& ny = v->column("ny", source);
    const auto& nz = v->column("nz", source);
    c.normals.resize(v->count, 3);
    for (long r = 0; r < v->count; ++r) c.normals.row(r) << nx[size_t(r)], ny[size_t(r)], nz[size_t(r)];
  }
  c.layout = std::move(ply);
  return c;
}

PointCloud read_point_cloud(const std::string& path) {
  if (is_point_text_file(path)) return read_xyz(path);
  require(lowercase_extension(path) == ".ply",
          "'" + path + "' is not a point cloud format FreeForm reads (.ply, .xyz, .pts, .txt)");
  formats::PlyFile ply = formats::read_ply_file(path);
  const formats::PlyElement* faces = ply.find("face");
  require(faces == nullptr || faces->count == 0, "PLY file '" + path + "' has faces: read it as a mesh");
  return point_cloud_from_ply(std::move(ply), path);
}

void scale_point_cloud(PointCloud& cloud, double scale) { cloud.positions *= scale; }

void write_point_cloud(const std::string& path, const PointCloud& cloud, const Points& positions, const Points& normals) {
  require(positions.rows() == cloud.positions.rows(), "internal: point count changed on output");
  const bool with_normals = cloud.normals.rows() > 0 && normals.rows() == positions.rows();
  if (cloud.text_format) {
    formats::AtomicOutput target(path);
    {
      std::ofstream out(target.temp_path());
      require(out.good(), "cannot write '" + path + "'");
      out.precision(9);
      for (long r = 0; r < positions.rows(); ++r) {
        out << positions(r, 0) << ' ' << positions(r, 1) << ' ' << positions(r, 2);
        if (with_normals) out << ' ' << normals(r, 0) << ' ' << normals(r, 1) << ' ' << normals(r, 2);
        out << '\n';
      }
      out.flush();
      require(out.good(), "cannot write '" + path + "' (disk full?)");
    }
    target.commit();
    return;
  }
  formats::PlyFile ply = cloud.layout;
  formats::PlyElement& v = *ply.find("vertex");
  const char* axes[] = {"x", "y", "z"};
  const char* naxes[] = {"nx", "ny", "nz"};
  for (int d = 0; d < 3; ++d) {
    auto& col = v.column(axes[d], path);
    for (long r = 0; r < positions.rows(); ++r) col[size_t(r)] = positions(r, d);
    if (with_normals) {
      auto& n = v.column(naxes[d], path);
      for (long r = 0; r < positions.rows(); ++r) n[size_t(r)] = normals(r, d);
    }
  }
  formats::write_ply_file(path, ply);
}

}  // namespace freeform::geometry
