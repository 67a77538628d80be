// Definitions behind modes/pressure_space.hpp (docs/locking.md).
#include "freeform/modes/pressure_space.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace freeform::modes {

PressureSpace pressure_frame(const Points& X, const VectorX& w) {
  PressureSpace s;
  const double W = w.sum();
  s.center = (X.transpose() * w) / W;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (long p = 0; p < X.rows(); ++p) {
    const Eigen::Vector3d d = X.row(p).transpose() - s.center;
    C += w(p) * d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  for (int a = 0; a < 3; ++a) s.axes.col(a) = eig.eigenvectors().col(2 - a);  // descending variance
  for (int a = 0; a < 3; ++a) {
    double h = 0;
    for (long p = 0; p < X.rows(); ++p) h = std::max(h, std::abs((X.row(p).transpose() - s.center).dot(s.axes.col(a))));
    s.half_extent(a) = h > 0 ? h : 1.0;
  }
  return s;
}

PressureSpace with_degree(PressureSpace frame, int max_degree) {
  std::array<int, 3> degree{};
  for (int a = 0; a < 3; ++a)
    degree[size_t(a)] = std::max(1, int(std::lround(max_degree * frame.half_extent(a) / frame.half_extent(0))));
  degree[0] = max_degree;
  frame.exponents.clear();
  for (int i = 0; i <= degree[0]; ++i)
    for (int j = 0; j <= degree[1]; ++j)
      for (int k = 0; k <= degree[2]; ++k)
        if (i + j + k <= max_degree) frame.exponents.push_back({i, j, k});
  return frame;
}

PressureSpace automatic_pressure_space(const Points& X, const VectorX& w, int max_degree) {
  return with_degree(pressure_frame(X, w), max_degree);
}

int default_pressure_degree(long m) {
  // switch points from the beam's bend (docs/locking.md): degree 2 is 3x better
  // than 1 at m = 8 and 12x at m = 10, 10x worse at m = 7; degree 3 is about 1.3x worse than
  // 2 at m = 32 and 5.5x better at m = 36. Degree 4 is already 6x better than 3 at m = 64
  // and 1.7x at 56 (worse at 48): the 3 -> 4 switch below is late, not yet moved (docs/locking.md)
  if (m < 8) return 1;
  int d = 2;
  for (long cap = 32; cap < m; cap *= 4) ++d;
  return d;
}

}  // namespace freeform::modes
