#pragma once
// Boundary-aware skinning weights (docs/design.md, "Boundary-aware modes"). Smooth global
// modes cannot vanish on a held region when pinned by penalties without losing most of their
// freedom, so the basis itself is built to vanish there:
//  - every eigenmode weight is s(X) * sum_k Psi_k(X) C_kj, with the blend
//      s(X) = 1 - (1 - t)^2, t = min(1, d(X) / delta), d = distance to the union of held and driven regions,
//    which is exactly 0 on those regions, has a nonzero slope at their boundary (a blend
//    with zero slope forces zero strain at a clamp and is stiffer, METHOD.md section 7) and is C1
//    at d = delta: the kinked min(1, d/delta) put a slope jump into every mode at d = delta,
//    which the smooth true field does not have (beam bend at nu = 0, m = 16: 1.5e-4 -> 6e-7);
//  - a driven region r gets a handle whose weight is exactly 1 on r and 0 on the held and
//    other driven regions: b_r(X) = d_o / (d_o + d_r) (d_o: distance to the others) plus the
//    blended RKPM correction that makes the weight discrete-harmonic (least Dirichlet energy
//    in the lambda + 4 mu metric), so a prescribed rigid motion of r is exact.
#include <limits>
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/geometry/region.hpp"

namespace freeform::modes {

struct BoundaryRegions {
  std::vector<geometry::Region> held;
  std::vector<geometry::Region> driven;
  double blend_width = 0;  ///< delta (m)

  bool empty() const { return held.empty() && driven.empty(); }
  std::vector<geometry::Region> all() const {
    std::vector<geometry::Region> r = held;
    r.insert(r.end(), driven.begin(), driven.end());
    return r;
  }

  /// s(X) and its gradient.
  double blend(const Eigen::Vector3d& x, Eigen::Vector3d* gradient) const {
    if (empty()) { gradient->setZero(); return 1.0; }
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    const double d = geometry::distance_to_union(all(), x, &g);
    if (d >= blend_width) { gradient->setZero(); return 1.0; }
    const double t = d / blend_width;
    *gradient = (2.0 * (1.0 - t) / blend_width) * g;
    return 1.0 - (1.0 - t) * (1.0 - t);
  }

  /// b_r(X) for driven region r, and its gradient.
  double driven_profile(size_t r, const Eigen::Vector3d& x, Eigen::Vector3d* gradient) const {
    std::vector<geometry::Region> others = held;
    for (size_t o = 0; o < driven.size(); ++o)
      if (o != r) others.push_back(driven[o]);
    Eigen::Vector3d gr, go;
    const double dr = driven[r].distance(x);
    gr = driven[r].distance_gradient(x);
    if (others.empty()) { gradient->setZero(); return 1.0; }
    const double d_o = geometry::distance_to_union(others, x, &go);
    const double sum = d_o + dr;
    if (sum <= 0) { gradient->setZero(); return 0.0; }
    *gradient = (dr * go - d_o * gr) / (sum * sum);
    return d_o / sum;
  }
};

}  // namespace freeform::modes
