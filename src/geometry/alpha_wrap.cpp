// CGAL 3D alpha wrapping (include/freeform/geometry/alpha_wrap.hpp).
#include "freeform/geometry/alpha_wrap.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/alpha_wrap_3.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <vector>

#include "freeform/core/error.hpp"
#include "freeform/geometry/point_cells.hpp"

namespace freeform::geometry {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;

TriangleMesh to_triangle_mesh(const Mesh& m) {
  TriangleMesh out;
  out.V.resize(long(m.number_of_vertices()), 3);
  std::vector<int> index(m.num_vertices(), -1);
  int next = 0;
  for (auto v : m.vertices()) {
    const Point& p = m.point(v);
    out.V.row(next) << p.x(), p.y(), p.z();
    index[size_t(v.idx())] = next++;
  }
  out.F.resize(long(m.number_of_faces()), 3);
  long f = 0;
  for (auto face : m.faces()) {
    int c = 0;
    for (auto v : CGAL::vertices_around_face(m.halfedge(face), m)) {
      require(c < 3, "alpha wrap returned a face that is not a triangle");
      out.F(f, c++) = index[size_t(v.idx())];
    }
    ++f;
  }
  return out;
}

void check(double alpha, double offset) {
  require(std::isfinite(alpha) && alpha > 0, "alpha wrap: alpha must be a positive length (volume.alpha)");
  require(std::isfinite(offset) && offset > 0, "alpha wrap: offset must be a positive length (volume.offset)");
}
}  // namespace


std::vector<long> one_point_per_cell(const Points& points, double cell) {
  const PointCells cells(points, cell);
  std::vector<long> kept;
  if (!cells.ok()) {
    kept.resize(size_t(points.rows()));
    std::iota(kept.begin(), kept.end(), 0L);
    return kept;
  }
  for (size_t c = 0; c < cells.cubes(); ++c) kept.push_back(cells.point(cells.begin(c)));
  std::sort(kept.begin(), kept.end());
  return kept;
}

TriangleMesh alpha_wrap_points(const Points& points, double alpha, double offset) {
  check(alpha, offset);
  require(points.rows() >= 4, "alpha wrap needs at least 4 points (got " + std::to_string(points.rows()) + ")");
  // samples closer than the offset tell the wrap nothing it uses (it stays offset away from
  // each): one per cell of that size. A 1M-Gaussian capture's 6.8M samples become 1.6M and
  // its wrap takes 4.0 s instead of 11.9, its volume 1e-4 smaller (docs/inputs.md).
  std::vector<long> kept = one_point_per_cell(points, offset);
  if (kept.size() < 4) kept = one_point_per_cell(points, 0);  // an object within one cell: every point
  std::vector<Point> pts;
  pts.reserve(kept.size());
  for (long i : kept) pts.emplace_back(points(i, 0), points(i, 1), points(i, 2));
  Mesh wrap;
  CGAL::alpha_wrap_3(pts, alpha, offset, wrap);
  return to_triangle_mesh(wrap);
}

TriangleMesh alpha_wrap_triangles(const TriangleMesh& soup, double alpha, double offset) {
  check(alpha, offset);
  require(soup.F.rows() > 0, "alpha wrap needs at least one triangle");
  std::vector<Point> pts;
  pts.reserve(size_t(soup.V.rows()));
  for (long i = 0; i < soup.V.rows(); ++i) pts.emplace_back(soup.V(i, 0), soup.V(i, 1), soup.V(i, 2));
  std::vector<std::array<std::size_t, 3>> faces(size_t(soup.F.rows()));
  for (long f = 0; f < soup.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) faces[size_t(f)][size_t(c)] = std::size_t(soup.F(f, c));
  Mesh wrap;
  CGAL::alpha_wrap_3(pts, faces, alpha, offset, wrap);
  return to_triangle_mesh(wrap);
}

long drop_small_components(TriangleMesh& mesh, double fraction) {
  // union-find over vertices joined by faces
  std::vector<int> parent(size_t(mesh.V.rows()));
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int a) {
    while (parent[size_t(a)] != a) a = parent[size_t(a)] = parent[size_t(parent[size_t(a)])];
    return a;
  };
  for (long f = 0; f < mesh.F.rows(); ++f)
    for (int c = 1; c < 3; ++c) parent[size_t(root(mesh.F(f, c)))] = root(mesh.F(f, 0));
  std::vector<double> volume(parent.size(), 0.0);
  std::vector<char> has_face(parent.size(), 0);
  for (long f = 0; f < mesh.F.rows(); ++f) {
    has_face[size_t(root(mesh.F(f, 0)))] = 1;
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    volume[size_t(root(mesh.F(f, 0)))] += a.dot(b.cross(c)) / 6.0;
  }
  double largest = 0;
  long components = 0;
  for (size_t v = 0; v < parent.size(); ++v)
    if (root(int(v)) == int(v) && has_face[v]) {
      largest = std::max(largest, std::abs(volume[v]));
      ++components;
    }
  std::vector<int> keep_faces;
  for (long f = 0; f < mesh.F.rows(); ++f)
    if (std::abs(volume[size_t(root(mesh.F(f, 0)))]) >= fraction * largest) keep_faces.push_back(int(f));
  long kept_components = 0;
  for (size_t v = 0; v < parent.size(); ++v)
    if (root(int(v)) == int(v) && has_face[v] && std::abs(volume[v]) >= fraction * largest) ++kept_components;
  if (long(keep_faces.size()) == mesh.F.rows()) return 0;
  // compact the vertices that remain
  std::vector<int> new_index(parent.size(), -1);
  TriangleMesh out;
  out.F.resize(long(keep_faces.size()), 3);
  int next = 0;
  for (size_t k = 0; k < keep_faces.size(); ++k)
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.F(keep_faces[k], c);
      if (new_index[size_t(v)] < 0) new_index[size_t(v)] = next++;
      out.F(long(k), c) = new_index[size_t(v)];
    }
  out.V.resize(next, 3);
  for (size_t v = 0; v < parent.size(); ++v)
    if (new_index[v] >= 0) out.V.row(new_index[v]) = mesh.V.row(long(v));
  mesh = std::move(out);
  return components - kept_components;
}

}  // namespace freeform::geometry
