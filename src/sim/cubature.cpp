// Definitions behind sim/cubature.hpp.
#include "freeform/sim/cubature.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

namespace freeform::sim {

Cubature select_cubature(const Points& X, const VectorX& volumes, double spacing, long count) {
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
