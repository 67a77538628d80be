// Definitions behind sim/reduced_model.hpp (METHOD.md section 5).
#include "freeform/sim/reduced_model.hpp"

#include <tbb/parallel_for.h>

namespace freeform::sim {

SkinnedPoints skin_points(const Points& points, const modes::HandleWeights& weights, bool with_gradients) {
  SkinnedPoints s;
  s.rest = points;
  const long P = points.rows(), n = weights.W.cols();
  s.handles = n;
  s.a.resize(4 * n, P);
  if (with_gradients) s.B.setZero(4 * n, 3 * P);
  tbb::parallel_for(0L, P, [&](long p) {
    const Eigen::Vector4d Xh(points(p, 0), points(p, 1), points(p, 2), 1.0);
    for (long j = 0; j < n; ++j) {
      const double w = weights.W(p, j);
      s.a.block<4, 1>(4 * j, p) = w * Xh;
      if (with_gradients) {
        const Eigen::RowVector3d g = weights.gradient.block<1, 3>(p, 3 * j);
        Eigen::Matrix<double, 4, 3> Bj = Xh * g;
        Bj.topRows<3>() += w * Eigen::Matrix3d::Identity();
        s.B.block<4, 3>(4 * j, 3 * p) = Bj;
      }
    }
  });
  return s;
}

}  // namespace freeform::sim
