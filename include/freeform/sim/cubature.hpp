#pragma once
// A cubature rule for the elastic energy (METHOD.md section 5: its cost per Newton step is
// what limits the frame rate): the same regular grid as the quadrature, coarsened k times per
// axis. Each coarse cell of k^3 quadrature cells becomes one point at the volume-weighted
// centroid of its material, weighted by that volume; its material is that of the quadrature
// point nearest to the centroid. The basis is evaluated at the centroid itself (weights are
// functions of X, not only of quadrature points), so the rule keeps the grid's symmetry, sums
// the volume exactly, integrates linear fields exactly, and is the full quadrature at k = 1.
// (Picking one member point per cell instead was 15% too soft on the beam at m = 32.)
#include <cmath>
#include <map>
#include <tuple>
#include <vector>

#include "freeform/core/types.hpp"

namespace freeform::sim {

struct Cubature {
  Points positions;          ///< P x 3 (m)
  VectorX weights;           ///< P volumes (m^3)
  std::vector<long> source;  ///< the quadrature point each takes its material from
  int coarsening = 1;        ///< k (0 for a fitted rule)
  bool fitted = false;       ///< weights fitted by NNLS (fitted_cubature.hpp), not a coarsened grid
  long size() const { return positions.rows(); }
};

/// X, volumes: the quadrature; spacing: its grid spacing h_q; count: the wanted number of
/// points (k = round((Q / count)^(1/3)), at least 1; count >= Q gives k = 1). count = 0 picks
/// k = 3, the default: measured on the beam (docs/simulation.md), k = 3 stays within 0.3% of the
/// full quadrature while even k, whose points line up with the kernel grid, let spurious soft
/// modes through.
inline Cubature select_cubature(const Points& X, const VectorX& volumes, double spacing, long count) {
  Cubature c;
  const long Q = X.rows();
  int k = 1;
  if (count > 0 && count < Q) k = std::max(1, int(std::lround(std::cbrt(double(Q) / double(count)))));
  if (count == 0) k = Q >= 27 * 64 ? 3 : 1;
  c.coarsening = k;
  if (k == 1) {
    c.positions = X;
    c.weights = volumes;
    c.source.resize(size_t(Q));
    for (long q = 0; q < Q; ++q) c.source[size_t(q)] = q;
    return c;
  }
  // quadrature points sit inside their cells, so the cell index comes back by flooring
  const Eigen::RowVector3d origin = X.colwise().minCoeff().array() - 0.5 * spacing;
  using Key = std::tuple<long, long, long>;
  std::map<Key, std::vector<long>> bins;
  for (long q = 0; q < Q; ++q) {
    const Eigen::RowVector3d r = (X.row(q) - origin) / (spacing * k);
    bins[{long(std::floor(r(0))), long(std::floor(r(1))), long(std::floor(r(2)))}].push_back(q);
  }
  c.positions.resize(long(bins.size()), 3);
  c.weights.resize(long(bins.size()));
  long i = 0;
  for (const auto& [key, members] : bins) {
    double v = 0;
    Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
    for (long q : members) { v += volumes(q); centroid += volumes(q) * X.row(q); }
    centroid /= v;
    long best = members.front();
    double best_d = 1e300;
    for (long q : members) {
      const double d = (X.row(q) - centroid).squaredNorm();
      if (d < best_d) { best_d = d; best = q; }
    }
    c.positions.row(i) = centroid;
    c.weights(i) = v;
    c.source.push_back(best);
    ++i;
  }
  return c;
}

}  // namespace freeform::sim
