// Definitions behind modes/pressure_space.hpp (docs/locking.md).
#include "freeform/modes/pressure_space.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

namespace freeform::modes {

namespace {

// Principal axes that depend on the body alone. Equal second moments (a square section, a cube)
// leave the axes of that eigenspace to the eigensolver's rounding: on the square beam two builds
// of the same code got frames 24 degrees apart, different half extents and so different
// pressure spaces, and static answers 5e-4 apart. Within a group of equal moments (1e-6 of the
// largest) the axes are the world axes projected into the group's eigenspace, the largest
// projection first (Gram-Schmidt); every axis then points along its largest component.
Eigen::Matrix3d canonical_axes(Eigen::Matrix3d axes, const Eigen::Vector3d& moments) {
  const double tolerance = 1e-6 * std::max(moments.cwiseAbs().maxCoeff(), 1e-300);
  for (int begin = 0; begin < 3;) {
    int end = begin + 1;
    while (end < 3 && std::abs(moments(end) - moments(end - 1)) <= tolerance) ++end;
    if (end - begin > 1) {
      const Eigen::MatrixXd space = axes.middleCols(begin, end - begin);  // orthonormal basis of the group
      std::vector<Eigen::Vector3d> chosen;
      for (int a = begin; a < end; ++a) {
        Eigen::Vector3d best = Eigen::Vector3d::Zero();
        for (int d = 0; d < 3; ++d) {
          Eigen::Vector3d v = space * (space.transpose() * Eigen::Vector3d::Unit(d));
          for (const auto& c : chosen) v -= c.dot(v) * c;
          if (v.norm() > best.norm() + 1e-9) best = v;  // ties keep the lower world axis
        }
        chosen.push_back(best.normalized());
        axes.col(a) = chosen.back();
      }
    }
    begin = end;
  }
  for (int a = 0; a < 3; ++a) {
    Eigen::Index at = 0;
    for (int d = 1; d < 3; ++d)
      if (std::abs(axes(d, a)) > std::abs(axes(at, a)) + 1e-9) at = d;
    if (axes(at, a) < 0) axes.col(a) *= -1;
  }
  return axes;
}

}  // namespace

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
  s.axes = canonical_axes(s.axes, eig.eigenvalues().reverse());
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
