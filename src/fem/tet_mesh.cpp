// Structured box meshes and the quadratic elevation (fem/tet_mesh.hpp).
#include "freeform/fem/tet_mesh.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include "freeform/core/error.hpp"

namespace freeform::fem {

std::vector<double> planes_with(double lo, double hi, double h, std::vector<double> required) {
  require(hi > lo && h > 0, "planes_with: empty interval or non-positive spacing");
  std::vector<double> cuts{lo, hi};
  for (double r : required)
    if (r > lo && r < hi) cuts.push_back(r);
  std::sort(cuts.begin(), cuts.end());
  std::vector<double> planes{lo};
  for (size_t i = 0; i + 1 < cuts.size(); ++i) {
    const double a = cuts[i], b = cuts[i + 1];
    if (b - a <= 1e-12 * (hi - lo)) continue;
    const long n = std::max<long>(1, long(std::ceil((b - a) / h - 1e-9)));
    for (long k = 1; k <= n; ++k) planes.push_back(k == n ? b : a + (b - a) * double(k) / double(n));
  }
  return planes;
}

TetMesh structured_box_mesh(const std::vector<double>& xs, const std::vector<double>& ys, const std::vector<double>& zs) {
  require(xs.size() >= 2 && ys.size() >= 2 && zs.size() >= 2, "structured_box_mesh: need two planes per axis");
  const long nx = long(xs.size()), ny = long(ys.size()), nz = long(zs.size());
  auto id = [&](long i, long j, long k) { return i + nx * (j + ny * k); };
  TetMesh mesh;
  mesh.vertices.resize(nx * ny * nz, 3);
  for (long k = 0; k < nz; ++k)
    for (long j = 0; j < ny; ++j)
      for (long i = 0; i < nx; ++i) mesh.vertices.row(id(i, j, k)) << xs[i], ys[j], zs[k];
  mesh.tets.resize(6 * (nx - 1) * (ny - 1) * (nz - 1), 4);
  // Kuhn's split: one tet per axis order, walking from corner (0,0,0) to (1,1,1).
  static constexpr int orders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  long t = 0;
  for (long k = 0; k + 1 < nz; ++k)
    for (long j = 0; j + 1 < ny; ++j)
      for (long i = 0; i + 1 < nx; ++i)
        for (const auto& order : orders) {
          std::array<long, 3> c{i, j, k};
          std::array<long, 4> v;
          v[0] = id(c[0], c[1], c[2]);
          for (int s = 0; s < 3; ++s) {
            ++c[order[s]];
            v[s + 1] = id(c[0], c[1], c[2]);
          }
          const double vol = tet_volume(mesh.vertices.row(v[0]), mesh.vertices.row(v[1]), mesh.vertices.row(v[2]),
                                        mesh.vertices.row(v[3]));
          if (vol < 0) std::swap(v[2], v[3]);
          mesh.tets.row(t++) << v[0], v[1], v[2], v[3];
        }
  return mesh;
}

QuadraticTetMesh elevate_to_quadratic(const TetMesh& mesh) {
  QuadraticTetMesh q;
  const long nv = mesh.vertices.rows();
  std::unordered_map<uint64_t, long> edge_node;
  edge_node.reserve(size_t(mesh.tets.rows()) * 2);
  std::vector<Vec3> extra;
  q.elements.resize(mesh.tets.rows(), 10);
  for (long t = 0; t < mesh.tets.rows(); ++t) {
    for (int c = 0; c < 4; ++c) q.elements(t, c) = mesh.tets(t, c);
    for (int e = 0; e < 6; ++e) {
      long a = mesh.tets(t, kTetEdges[e][0]), b = mesh.tets(t, kTetEdges[e][1]);
      if (a > b) std::swap(a, b);
      const uint64_t key = uint64_t(a) * uint64_t(nv) + uint64_t(b);
      auto [it, inserted] = edge_node.try_emplace(key, nv + long(extra.size()));
      if (inserted) extra.push_back(0.5 * (mesh.vertices.row(a) + mesh.vertices.row(b)).transpose());
      q.elements(t, 4 + e) = it->second;
    }
  }
  q.nodes.resize(nv + long(extra.size()), 3);
  q.nodes.topRows(nv) = mesh.vertices;
  for (size_t i = 0; i < extra.size(); ++i) q.nodes.row(nv + long(i)) = extra[i].transpose();
  return q;
}

double total_volume(const TetMesh& mesh) {
  double v = 0;
  for (long t = 0; t < mesh.tets.rows(); ++t)
    v += tet_volume(mesh.vertices.row(mesh.tets(t, 0)), mesh.vertices.row(mesh.tets(t, 1)),
                    mesh.vertices.row(mesh.tets(t, 2)), mesh.vertices.row(mesh.tets(t, 3)));
  return v;
}

}  // namespace freeform::fem
