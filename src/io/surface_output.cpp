#include "freeform/io/surface_output.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "freeform/core/error.hpp"
#include "freeform/formats/atomic_file.hpp"

namespace freeform::io {

using formats::AtomicOutput;

namespace {
template <typename Body>
void write_atomically(const std::string& path, std::ios::openmode mode, Body body) {
  AtomicOutput out(path);
  {
    std::ofstream f(out.temp_path(), mode);
    require(f.good(), "cannot write '" + path + "'");
    body(f);
    f.flush();
    require(f.good(), "cannot write '" + path + "' (disk full?)");
  }
  out.commit();
}
}  // namespace

void write_obj(const std::string& path, const geometry::TriangleMesh& mesh) {
  write_atomically(path, std::ios::out, [&](std::ofstream& f) {
    char line[128];
    for (long v = 0; v < mesh.V.rows(); ++v) {
      std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2));
      f << line;
    }
    for (long t = 0; t < mesh.F.rows(); ++t) f << "f " << mesh.F(t, 0) + 1 << ' ' << mesh.F(t, 1) + 1 << ' ' << mesh.F(t, 2) + 1 << '\n';
  });
}

void write_ply(const std::string& path, const geometry::TriangleMesh& mesh) {
  write_atomically(path, std::ios::out | std::ios::binary, [&](std::ofstream& f) {
    f << "ply\nformat binary_little_endian 1.0\ncomment written by FreeForm\nelement vertex " << mesh.V.rows()
      << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << mesh.F.rows()
      << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (long v = 0; v < mesh.V.rows(); ++v)
      for (int d = 0; d < 3; ++d) {
        const float x = float(mesh.V(v, d));
        f.write(reinterpret_cast<const char*>(&x), 4);
      }
    for (long t = 0; t < mesh.F.rows(); ++t) {
      const unsigned char three = 3;
      f.write(reinterpret_cast<const char*>(&three), 1);
      for (int d = 0; d < 3; ++d) {
        const int i = mesh.F(t, d);
        f.write(reinterpret_cast<const char*>(&i), 4);
      }
    }
  });
}

void write_vtu(const std::string& path, const geometry::TriangleMesh& mesh, const geometry::TriangleMesh& rest) {
  write_atomically(path, std::ios::out, [&](std::ofstream& f) {
    f << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      << " <UnstructuredGrid>\n  <Piece NumberOfPoints=\"" << mesh.V.rows() << "\" NumberOfCells=\"" << mesh.F.rows() << "\">\n"
      << "   <PointData Vectors=\"displacement\">\n    <DataArray type=\"Float64\" Name=\"displacement\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    char line[128];
    for (long v = 0; v < mesh.V.rows(); ++v) {
      std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", mesh.V(v, 0) - rest.V(v, 0), mesh.V(v, 1) - rest.V(v, 1),
                    mesh.V(v, 2) - rest.V(v, 2));
      f << line;
    }
    f << "    </DataArray>\n   </PointData>\n   <Points>\n    <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    for (long v = 0; v < mesh.V.rows(); ++v) {
      std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2));
      f << line;
    }
    f << "    </DataArray>\n   </Points>\n   <Cells>\n    <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n";
    for (long t = 0; t < mesh.F.rows(); ++t) f << mesh.F(t, 0) << ' ' << mesh.F(t, 1) << ' ' << mesh.F(t, 2) << '\n';
    f << "    </DataArray>\n    <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n";
    for (long t = 0; t < mesh.F.rows(); ++t) f << 3 * (t + 1) << '\n';
    f << "    </DataArray>\n    <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
    for (long t = 0; t < mesh.F.rows(); ++t) f << "5\n";
    f << "    </DataArray>\n   </Cells>\n  </Piece>\n </UnstructuredGrid>\n</VTKFile>\n";
  });
}

void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& entries) {
  write_atomically(path, std::ios::out, [&](std::ofstream& f) {
    f << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n <Collection>\n";
    for (const auto& [t, file] : entries) f << "  <DataSet timestep=\"" << t << "\" part=\"0\" file=\"" << file << "\"/>\n";
    f << " </Collection>\n</VTKFile>\n";
  });
}

void write_png_rgb(const std::string& path, int width, int height, const std::vector<unsigned char>& image) {
  require(width > 0 && height > 0 && image.size() == size_t(width) * size_t(height) * 3, "internal: PNG size and pixels disagree");
  AtomicOutput out(path);
  {
    FILE* fp = std::fopen(out.temp_path().c_str(), "wb");
    require(fp != nullptr, "cannot write '" + path + "'");
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    if (!png || !info || setjmp(png_jmpbuf(png))) {
      png_destroy_write_struct(&png, &info);
      std::fclose(fp);
      throw Error("cannot encode PNG '" + path + "'");
    }
    png_init_io(png, fp);
    png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int y = 0; y < height; ++y) png_write_row(png, const_cast<png_bytep>(image.data() + size_t(y) * size_t(width) * 3));
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    require(std::fclose(fp) == 0, "cannot write '" + path + "' (disk full?)");
  }
  out.commit();
}

void write_png_preview(const std::string& path, const std::vector<geometry::TriangleMesh>& meshes,
                       const std::vector<std::array<unsigned char, 3>>& colours, const Eigen::Vector3d& view,
                       int width, int height) {
  require(width > 0 && height > 0 && meshes.size() == colours.size(), "bad preview size");
  // camera frame: look along -view, up is the world axis least aligned with it
  const Eigen::Vector3d w = view.normalized();
  Eigen::Vector3d up = std::abs(w.y()) < 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d u = up.cross(w).normalized(), v = w.cross(u);
  double lo_u = 1e300, hi_u = -1e300, lo_v = 1e300, hi_v = -1e300;
  for (const auto& m : meshes)
    for (long i = 0; i < m.V.rows(); ++i) {
      const Eigen::Vector3d p = m.V.row(i).transpose();
      lo_u = std::min(lo_u, p.dot(u)); hi_u = std::max(hi_u, p.dot(u));
      lo_v = std::min(lo_v, p.dot(v)); hi_v = std::max(hi_v, p.dot(v));
    }
  const double span = std::max(hi_u - lo_u, (hi_v - lo_v) * width / double(height)) * 1.1 + 1e-300;
  const double scale = width / span, cu = 0.5 * (lo_u + hi_u), cv = 0.5 * (lo_v + hi_v);
  std::vector<unsigned char> image(size_t(width * height * 3), 255);
  std::vector<double> depth(size_t(width * height), -std::numeric_limits<double>::infinity());
  const Eigen::Vector3d light = (w + 0.5 * v + 0.3 * u).normalized();
  for (size_t mi = 0; mi < meshes.size(); ++mi) {
    const auto& m = meshes[mi];
    for (long t = 0; t < m.F.rows(); ++t) {
      Eigen::Vector3d p[3];
      double sx[3], sy[3], sz[3];
      for (int c = 0; c < 3; ++c) {
        p[c] = m.V.row(m.F(t, c)).transpose();
        sx[c] = (p[c].dot(u) - cu) * scale + 0.5 * width;
        sy[c] = 0.5 * height - (p[c].dot(v) - cv) * scale;
        sz[c] = p[c].dot(w);
      }
      const Eigen::Vector3d n = (p[1] - p[0]).cross(p[2] - p[0]);
      if (n.norm() == 0) continue;
      const double shade = 0.35 + 0.65 * std::abs(n.normalized().dot(light));
      const int x0 = std::max(0, int(std::floor(std::min({sx[0], sx[1], sx[2]}))));
      const int x1 = std::min(width - 1, int(std::ceil(std::max({sx[0], sx[1], sx[2]}))));
      const int y0 = std::max(0, int(std::floor(std::min({sy[0], sy[1], sy[2]}))));
      const int y1 = std::min(height - 1, int(std::ceil(std::max({sy[0], sy[1], sy[2]}))));
      const double area = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sx[2] - sx[0]) * (sy[1] - sy[0]);
      if (std::abs(area) < 1e-12) continue;
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const double px = x + 0.5, py = y + 0.5;
          const double b0 = ((sx[1] - px) * (sy[2] - py) - (sx[2] - px) * (sy[1] - py)) / area;
          const double b1 = ((sx[2] - px) * (sy[0] - py) - (sx[0] - px) * (sy[2] - py)) / area;
          const double b2 = 1 - b0 - b1;
          if (b0 < 0 || b1 < 0 || b2 < 0) continue;
          const double z = b0 * sz[0] + b1 * sz[1] + b2 * sz[2];
          const size_t at = size_t(y * width + x);
          if (z <= depth[at]) continue;
          depth[at] = z;
          for (int c = 0; c < 3; ++c) image[3 * at + size_t(c)] = static_cast<unsigned char>(colours[mi][size_t(c)] * shade);
        }
    }
  }
  write_png_rgb(path, width, height, image);
}

geometry::TriangleMesh box_surface(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int resolution) {
  const Eigen::Vector3d ext = hi - lo;
  const double h = ext.maxCoeff() / std::max(1, resolution);
  Eigen::Array3i n;
  for (int d = 0; d < 3; ++d) n(d) = std::max(1, int(std::lround(ext(d) / h)));
  std::vector<Eigen::Vector3d> verts;
  std::vector<Eigen::Vector3i> tris;
  // one grid per face: axis a fixed at lo or hi, the other two (b, c) gridded
  for (int a = 0; a < 3; ++a)
    for (int side = 0; side < 2; ++side) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      const int base = int(verts.size());
      for (int j = 0; j <= n(c); ++j)
        for (int i = 0; i <= n(b); ++i) {
          Eigen::Vector3d p;
          p(a) = side ? hi(a) : lo(a);
          p(b) = lo(b) + ext(b) * i / n(b);
          p(c) = lo(c) + ext(c) * j / n(c);
          verts.push_back(p);
        }
      for (int j = 0; j < n(c); ++j)
        for (int i = 0; i < n(b); ++i) {
          const int v00 = base + j * (n(b) + 1) + i, v10 = v00 + 1, v01 = v00 + n(b) + 1, v11 = v01 + 1;
          if (side) { tris.emplace_back(v00, v10, v11); tris.emplace_back(v00, v11, v01); }
          else { tris.emplace_back(v00, v11, v10); tris.emplace_back(v00, v01, v11); }
        }
    }
  geometry::TriangleMesh m;
  m.V.resize(long(verts.size()), 3);
  for (size_t i = 0; i < verts.size(); ++i) m.V.row(long(i)) = verts[i].transpose();
  m.F.resize(long(tris.size()), 3);
  for (size_t i = 0; i < tris.size(); ++i) m.F.row(long(i)) = tris[i].transpose();
  return m;
}

}  // namespace freeform::io
