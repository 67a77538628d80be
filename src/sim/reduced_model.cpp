// Definitions behind sim/reduced_model.hpp (METHOD.md section 5).
#include "freeform/sim/reduced_model.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "freeform/core/error.hpp"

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

double SkinnedPoints::largest_move(const HandleMatrix& D) const {
  // three dot products per point with D's rows (D^T's columns, contiguous) in one pass over a:
  // the product D a repacks all of a (4n x P) at every call, which cost about as much as the
  // gradient evaluation's own pass at m = 32 (docs/benchmarks.md, "ffsim on the beam")
  const Eigen::Matrix<double, Eigen::Dynamic, 3> Dt = D.transpose();
  double largest = 0;
  for (long p = 0; p < a.cols(); ++p) {
    const auto ap = a.col(p);
    const Eigen::Vector3d u(Dt.col(0).dot(ap), Dt.col(1).dot(ap), Dt.col(2).dot(ap));
    largest = std::max(largest, u.squaredNorm());
  }
  return std::sqrt(largest);
}

Points WeightedPoints::positions(const HandleMatrix& Z) const {
  const long P = size(), n = weights.W.cols();
  require(Z.cols() == 4 * n, "internal: weighted points of " + std::to_string(n) + " handles, state of " + std::to_string(Z.cols() / 4));
  Points x(P, 3);
  tbb::parallel_for(0L, P, [&](long p) {
    Eigen::Matrix<double, 3, 4> A = Eigen::Matrix<double, 3, 4>::Zero();  // sum_j W_pj Z_j
    for (long j = 0; j < n; ++j) A.noalias() += weights.W(p, j) * Z.middleCols<4>(4 * j);
    const Eigen::Vector3d X = rest.row(p).transpose();
    x.row(p) = (X + A.leftCols<3>() * X + A.col(3)).transpose();
  });
  return x;
}

Eigen::MatrixX3d WeightedPoints::deformation_gradients(const HandleMatrix& Z) const {
  const long P = size(), n = weights.W.cols();
  require(Z.cols() == 4 * n && weights.gradient.rows() == P && weights.gradient.cols() == 3 * n,
          "internal: weighted points without the gradients of their " + std::to_string(n) + " handles");
  Eigen::MatrixX3d F(3 * P, 3);
  tbb::parallel_for(0L, P, [&](long p) {
    const Eigen::Vector4d Xh(rest(p, 0), rest(p, 1), rest(p, 2), 1.0);
    Eigen::Matrix3d Fp = Eigen::Matrix3d::Identity();
    for (long j = 0; j < n; ++j) {
      const auto Zj = Z.middleCols<4>(4 * j);
      Fp.noalias() += weights.W(p, j) * Zj.leftCols<3>() + (Zj * Xh) * weights.gradient.block<1, 3>(p, 3 * j);
    }
    F.middleRows<3>(3 * p) = Fp;
  });
  return F;
}

}  // namespace freeform::sim
