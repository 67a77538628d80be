// Definitions behind quadrature/grid_quadrature.hpp (METHOD.md section 1).
#include "freeform/quadrature/grid_quadrature.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "freeform/core/error.hpp"

namespace freeform::quadrature {

namespace {
/// Subtracts the intervals [lo_j, hi_j] from a sorted list of disjoint inside intervals.
void subtract_interval(std::vector<std::pair<double, double>>& inside, double lo, double hi) {
  if (!(lo < hi)) return;
  std::vector<std::pair<double, double>> out;
  out.reserve(inside.size() + 1);
  for (auto [a, b] : inside) {
    if (hi <= a || lo >= b) { out.emplace_back(a, b); continue; }
    if (a < lo) out.emplace_back(a, lo);
    if (hi < b) out.emplace_back(hi, b);
  }
  inside.swap(out);
}
}  // namespace

Quadrature build_grid_quadrature(const geometry::Solid& solid, const GridQuadratureOptions& options,
                                 const std::vector<geometry::Region>& excluded) {
  require(options.spacing > 0 && std::isfinite(options.spacing),
          "quadrature spacing must be positive (got " + std::to_string(options.spacing) + "); set quadrature.spacing");
  require(options.cross_samples >= 1, "quadrature cross samples must be at least 1");
  const geometry::AABB box = solid.bounds();
  require(!box.empty() && box.longest_side() > 0, "the solid has an empty bounding box");
  // The grid is fitted to the bounding box: n_d = max(ceil(extent_d / h), n_min) cells per
  // axis of size extent_d / n_d <= h, so no cell sticks out of the box and a box body has no
  // partial cells.
  const Eigen::Vector3d ext = box.extent();
  const long n_min = std::max(1, options.min_cells_across);
  const long nx = std::max(n_min, long(std::ceil(ext.x() / options.spacing - 1e-9)));
  const long ny = std::max(n_min, long(std::ceil(ext.y() / options.spacing - 1e-9)));
  const long nz = std::max(n_min, long(std::ceil(ext.z() / options.spacing - 1e-9)));
  const double hx = ext.x() / double(nx), hy = ext.y() / double(ny), hz = ext.z() / double(nz);
  const double cells = double(nx) * double(ny) * double(nz);
  require(cells < 2.5e8, "quadrature grid of " + std::to_string(nx) + " x " + std::to_string(ny) + " x " +
                             std::to_string(nz) + " cells is too large; increase quadrature.spacing");
  const int s = options.cross_samples;
  const double sub_area = (hy / s) * (hz / s);
  const double cell_volume = hx * hy * hz;

  // One column of cells (fixed j, k) per task; each keeps its own output list.
  struct Cell { Eigen::Vector3d moment; double volume; };
  std::vector<std::vector<std::pair<long, Cell>>> columns(static_cast<size_t>(ny * nz));
  tbb::parallel_for(0L, ny * nz, [&](long jk) {
    const long j = jk % ny, k = jk / ny;
    std::vector<double> volume(static_cast<size_t>(nx), 0.0);
    std::vector<Eigen::Vector3d> moment(static_cast<size_t>(nx), Eigen::Vector3d::Zero());
    std::vector<double> xs;
    std::vector<std::pair<double, double>> inside;
    for (int a = 0; a < s; ++a)
      for (int b = 0; b < s; ++b) {
        const double y = box.lo.y() + (double(j) + (a + 0.5) / s) * hy;
        const double z = box.lo.z() + (double(k) + (b + 0.5) / s) * hz;
        solid.line_crossings(y, z, xs);
        inside.clear();
        for (size_t i = 0; i + 1 < xs.size(); i += 2) inside.emplace_back(xs[i], xs[i + 1]);
        for (const auto& r : excluded) {
          const auto [lo, hi] = r.line_interval(y, z);
          subtract_interval(inside, lo, hi);
        }
        for (auto [x0, x1] : inside) {
          const long i0 = std::clamp(long(std::floor((x0 - box.lo.x()) / hx)), 0L, nx - 1);
          const long i1 = std::clamp(long(std::floor((x1 - box.lo.x()) / hx)), 0L, nx - 1);
          for (long i = i0; i <= i1; ++i) {
            const double c0 = box.lo.x() + double(i) * hx, c1 = c0 + hx;
            const double lo = std::max(x0, c0), hi = std::min(x1, c1);
            if (hi <= lo) continue;
            const double v = (hi - lo) * sub_area;
            volume[size_t(i)] += v;
            moment[size_t(i)] += v * Eigen::Vector3d(0.5 * (lo + hi), y, z);
          }
        }
      }
    auto& out = columns[size_t(jk)];
    for (long i = 0; i < nx; ++i)
      if (volume[size_t(i)] > options.min_fraction * cell_volume)
        out.push_back({i, Cell{moment[size_t(i)], volume[size_t(i)]}});
  });

  size_t total = 0;
  for (const auto& c : columns) total += c.size();
  Quadrature q;
  q.spacing = std::max({hx, hy, hz});
  q.points.resize(long(total), 3);
  q.volumes.resize(long(total));
  long row = 0;
  for (const auto& c : columns)
    for (const auto& [i, cell] : c) {
      q.points.row(row) = (cell.moment / cell.volume).transpose();
      q.volumes(row) = cell.volume;
      ++row;
    }
  require(total > 0, "no quadrature point lies inside " + solid.describe() +
                         " (after removing held and driven regions); decrease quadrature.spacing or check the regions");
  return q;
}

}  // namespace freeform::quadrature
