#pragma once
// A cubature rule for the elastic energy (METHOD.md section 5: its cost per Newton step is
// what limits the frame rate): the same regular grid as the quadrature, coarsened k times per
// axis. Each coarse cell of k^3 quadrature cells becomes one point at the volume-weighted
// centroid of its material, weighted by that volume; its material is that of the quadrature
// point nearest to the centroid. The basis is evaluated at the centroid itself (weights are
// functions of X, not only of quadrature points), so the rule keeps the grid's symmetry, sums
// the volume exactly, integrates linear fields exactly, and is the full quadrature at k = 1.
// (Picking one member point per cell instead was 15% too soft on the beam at m = 32.)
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
Cubature select_cubature(const Points& X, const VectorX& volumes, double spacing, long count);

}  // namespace freeform::sim
