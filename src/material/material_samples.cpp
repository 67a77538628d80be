// Materials from per-point samples (include/freeform/material/material_samples.hpp).
#include "freeform/material/material_samples.hpp"

#include <nanoflann.hpp>
#include <tbb/parallel_for.h>

namespace freeform::material {

PointMaterials assign_materials(const Points& points, const Material& base, const std::vector<MaterialOverride>& overrides,
                                const MaterialSamples& samples) {
  if (samples.empty() || samples.points.rows() == 0) return assign_materials(points, base, overrides);
  using Tree = nanoflann::KDTreeEigenMatrixAdaptor<Points, 3, nanoflann::metric_L2_Simple>;
  const Tree tree(3, std::cref(samples.points), 16);
  PointMaterials out;
  out.density.resize(points.rows());
  out.lame.resize(points.rows(), 2);
  tbb::parallel_for(0L, points.rows(), [&](long q) {
    Eigen::Index nearest = 0;
    double d2 = 0;
    tree.index->knnSearch(points.row(q).data(), 1, &nearest, &d2);
    Material m = base;
    if (samples.youngs.size()) m.youngs = samples.youngs(nearest);
    if (samples.poisson.size()) m.poisson = samples.poisson(nearest);
    if (samples.density.size()) m.density = samples.density(nearest);
    store(out, q, overridden(m, overrides, points.row(q).transpose()));
  });
  return out;
}

}  // namespace freeform::material
