#pragma once
// Finds the tetrahedron that contains a point (uniform bins of tet bounding boxes), for
// evaluating the FEM field at probe points and surface vertices. A point just outside the mesh
// (a curved surface's vertex outside its tetrahedral approximation) gets the nearest tet in
// barycentric terms, i.e. a short extrapolation.
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "freeform/fem/tet_mesh.hpp"

namespace freeform::fem {

struct TetLocation {
  long tet = -1;
  Eigen::Vector4d barycentric = Eigen::Vector4d::Zero();
  double outside = 0;  ///< -min(barycentric) if the point is outside every tet, else 0
};

class TetLocator {
public:
  TetLocator(const Points& vertices, const Tets& tets) : V_(vertices), T_(tets) {
    lo_ = V_.colwise().minCoeff().transpose();
    const Eigen::Vector3d hi = V_.colwise().maxCoeff().transpose();
    const double volume = std::max((hi - lo_).prod(), 1e-300);
    // about two tets per bin
    cell_ = std::cbrt(2.0 * volume / double(std::max<long>(1, T_.rows())));
    for (int k = 0; k < 3; ++k) dims_[k] = std::max(1L, long(std::ceil((hi(k) - lo_(k)) / cell_)) + 1);
    bins_.assign(size_t(dims_[0] * dims_[1] * dims_[2]) + 1, 0);
    std::vector<std::array<long, 6>> range(T_.rows());
    for (long t = 0; t < T_.rows(); ++t) {
      Eigen::Vector3d a = V_.row(T_(t, 0)).transpose(), b = a;
      for (int c = 1; c < 4; ++c) {
        a = a.cwiseMin(V_.row(T_(t, c)).transpose());
        b = b.cwiseMax(V_.row(T_(t, c)).transpose());
      }
      for (int k = 0; k < 3; ++k) {
        range[t][k] = bin_of(a(k), k);
        range[t][3 + k] = bin_of(b(k), k);
      }
    }
    for (int pass = 0; pass < 2; ++pass) {
      for (long t = 0; t < T_.rows(); ++t)
        for (long k = range[t][2]; k <= range[t][5]; ++k)
          for (long j = range[t][1]; j <= range[t][4]; ++j)
            for (long i = range[t][0]; i <= range[t][3]; ++i) {
              const size_t b = size_t(i + dims_[0] * (j + dims_[1] * k));
              if (pass == 0) ++bins_[b + 1];
              else items_[fill_[b]++] = t;
            }
      if (pass == 0) {
        for (size_t b = 1; b < bins_.size(); ++b) bins_[b] += bins_[b - 1];
        items_.resize(bins_.back());
        fill_.assign(bins_.begin(), bins_.end() - 1);
      }
    }
  }

  Eigen::Vector4d barycentric(long t, const Eigen::Vector3d& x) const {
    const Eigen::Vector3d a = V_.row(T_(t, 0)).transpose();
    Eigen::Matrix3d D;
    for (int c = 0; c < 3; ++c) D.col(c) = V_.row(T_(t, c + 1)).transpose() - a;
    const Eigen::Vector3d l = D.partialPivLu().solve(x - a);
    return Eigen::Vector4d(1 - l.sum(), l(0), l(1), l(2));
  }

  TetLocation locate(const Eigen::Vector3d& x) const {
    TetLocation best;
    best.outside = std::numeric_limits<double>::infinity();
    long c[3];
    for (int k = 0; k < 3; ++k) c[k] = bin_of(x(k), k);
    // the point's own bin first, then growing shells until some tet contains it (or all bins seen)
    const long max_ring = std::max({dims_[0], dims_[1], dims_[2]});
    for (long ring = 0; ring <= max_ring; ++ring) {
      for (long k = c[2] - ring; k <= c[2] + ring; ++k)
        for (long j = c[1] - ring; j <= c[1] + ring; ++j)
          for (long i = c[0] - ring; i <= c[0] + ring; ++i) {
            if (std::max({std::abs(i - c[0]), std::abs(j - c[1]), std::abs(k - c[2])}) != ring) continue;
            if (i < 0 || j < 0 || k < 0 || i >= dims_[0] || j >= dims_[1] || k >= dims_[2]) continue;
            const size_t b = size_t(i + dims_[0] * (j + dims_[1] * k));
            for (size_t n = bins_[b]; n < bins_[b + 1]; ++n) {
              const Eigen::Vector4d l = barycentric(items_[n], x);
              const double out = std::max(0.0, -l.minCoeff());
              if (out < best.outside) best = {items_[n], l, out};
            }
          }
      if (best.outside <= 1e-10 || (ring >= 1 && best.tet >= 0)) break;
    }
    if (best.outside <= 1e-10) best.outside = 0;
    return best;
  }

private:
  long bin_of(double v, int k) const { return std::clamp(long(std::floor((v - lo_(k)) / cell_)), 0L, dims_[k] - 1); }
  const Points& V_;
  const Tets& T_;
  Eigen::Vector3d lo_;
  double cell_ = 1;
  long dims_[3] = {1, 1, 1};
  std::vector<size_t> bins_, fill_;
  std::vector<long> items_;
};

}  // namespace freeform::fem
