#pragma once
// Regular-grid quadrature over a solid (METHOD.md section 1; the paper's ablation: a regular
// grid beats random samples). One point per grid cell that holds material, with the volume of
// the material in the cell and placed at its centroid. Partial volumes are integrated exactly
// along x (from the solid's line crossings) and with an s x s midpoint rule across, so
// sum_q V_q converges to the true volume as the spacing shrinks, and planes normal to x (the
// beam's clamp) cut cells exactly. Material inside `excluded` regions (held or driven regions
// of boundary-aware modes) is left out: it does not deform, so it holds no elastic energy.
#include <vector>

#include "freeform/core/error.hpp"
#include "freeform/core/types.hpp"
#include "freeform/geometry/region.hpp"
#include "freeform/geometry/solid.hpp"

namespace freeform::quadrature {

/// Quadrature points (Q x 3, metres) and their volumes (Q, m^3).
struct Quadrature {
  Points points;
  VectorX volumes;
  double spacing = 0;     ///< largest cell side (cells are fitted to the bounding box, <= the requested h_q)
  double total_volume() const { return volumes.sum(); }
  long size() const { return points.rows(); }
};

struct GridQuadratureOptions {
  double spacing = 0;        ///< cell size h_q (m); must be > 0
  int cross_samples = 4;     ///< s: sub-lines per cell side across x
  /// cells whose material fraction is below this are dropped (they would give near-empty rows)
  double min_fraction = 1e-6;
  /// at least this many cells across every axis of the bounding box: one point per cell is the
  /// midpoint rule across a thin plate or rod, which under-integrates bending (int z^2 dz) by
  /// 1/n^2 with n cells (2 cells: 25% too soft; 6: 3%)
  int min_cells_across = 6;
};

/// Builds the grid quadrature of `solid` minus the union of `excluded` regions.
Quadrature build_grid_quadrature(const geometry::Solid& solid, const GridQuadratureOptions& options,
                                 const std::vector<geometry::Region>& excluded = {});

}  // namespace freeform::quadrature
