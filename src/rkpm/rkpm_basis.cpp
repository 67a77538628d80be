// RKPM shape functions at points: the definitions behind rkpm/rkpm_basis.hpp (the equations
// are in its header comment). Compiled once here rather than inline in every unit that includes
// the header: Eigen's 4 x 4 eigen-solver and TBB's loops cost each includer ~15 s (docs/design.md).
#include "freeform/rkpm/rkpm_basis.hpp"

#include <Eigen/Dense>
#include <tbb/parallel_for.h>

#include <array>
#include <limits>
#include <sstream>

#include "freeform/core/error.hpp"

namespace freeform::rkpm {

void BasisAtPoints::keep_columns(const std::vector<int>& renumbered, long new_cols) {
  long w = 0;
  for (long p = 0; p < rows; ++p) {
    const long start = w, end = row_start[size_t(p + 1)];
    for (long e = row_start[size_t(p)]; e < end; ++e) {
      const int c = renumbered[size_t(col[size_t(e)])];
      if (c < 0) continue;
      col[size_t(w)] = c;
      value[size_t(w)] = value[size_t(e)];
      gradient[size_t(w)] = gradient[size_t(e)];
      ++w;
    }
    row_start[size_t(p)] = start;
  }
  row_start[size_t(rows)] = w;
  col.resize(size_t(w));
  value.resize(size_t(w));
  gradient.resize(size_t(w));
  cols = new_cols;
}

SparseRowMatrix BasisAtPoints::value_matrix() const {
  SparseRowMatrix m(rows, cols);
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(col.size());
  for (long p = 0; p < rows; ++p)
    for (long e = row_start[size_t(p)]; e < row_start[size_t(p + 1)]; ++e) t.emplace_back(p, col[size_t(e)], value[size_t(e)]);
  m.setFromTriplets(t.begin(), t.end());
  return m;
}

BasisAtPoints evaluate_rkpm_basis(const KernelSet& kernels, const Points& points, const BasisOptions& options,
                                  MomentStats* stats, std::vector<char>* failed) {
  using Mat4 = Eigen::Matrix4d;
  using Vec4 = Eigen::Vector4d;
  const long P = points.rows();
  const double inv_a = 1.0 / kernels.basis_scale();

  // pass 1: how many kernels cover each point, so pass 2 writes straight into the final
  // arrays (no per-point buffers: at 1e6 points the basis alone is ~2 GB)
  BasisAtPoints out;
  out.rows = P;
  out.cols = kernels.size();
  out.row_start.assign(static_cast<size_t>(P + 1), 0);
  tbb::parallel_for(tbb::blocked_range<long>(0, P, 512), [&](const tbb::blocked_range<long>& range) {
    std::vector<std::pair<Eigen::Index, double>> scratch;
    std::vector<int> cover;
    for (long p = range.begin(); p != range.end(); ++p) {
      kernels.covering(points.row(p).data(), scratch, cover);
      out.row_start[size_t(p + 1)] = long(cover.size());
    }
  });
  for (long p = 0; p < P; ++p) out.row_start[size_t(p + 1)] += out.row_start[size_t(p)];
  const size_t nnz = size_t(out.row_start.back());
  out.col.resize(nnz);
  out.value.resize(nnz);
  // zero, not Eigen's uninitialised default: a failed point (flagged in `failed`) keeps these
  if (options.with_gradients) out.gradient.assign(nnz, Eigen::Vector3d::Zero());
  std::vector<double> condition(static_cast<size_t>(P), 0.0);
  std::vector<int> covering_count(static_cast<size_t>(P), 0);

  tbb::parallel_for(tbb::blocked_range<long>(0, P, 256), [&](const tbb::blocked_range<long>& range) {
    std::vector<std::pair<Eigen::Index, double>> scratch;
    std::vector<int> cover;
    std::vector<double> phi;
    std::vector<Eigen::Vector3d> dphi;
    std::vector<Vec4> H;
    for (long p = range.begin(); p != range.end(); ++p) {
      const Eigen::Vector3d x = points.row(p).transpose();
      kernels.covering(x.data(), scratch, cover);
      const size_t n = cover.size();
      const size_t o = size_t(out.row_start[size_t(p)]);
      covering_count[size_t(p)] = int(n);
      std::copy(cover.begin(), cover.end(), out.col.begin() + long(o));
      if (n < 4) { condition[size_t(p)] = std::numeric_limits<double>::infinity(); continue; }
      phi.resize(n);
      dphi.resize(n);
      H.resize(n);
      // dM/dx_c = sum_k dphi_k/dx_c H_k H_k^T + (e_{c+1} m^T + m e_{c+1}^T) / a, where
      // m = sum_k phi_k H_k is M's first column (H_0 = 1): four outer products per kernel.
      Mat4 M = Mat4::Zero();
      std::array<Mat4, 3> dM{Mat4::Zero(), Mat4::Zero(), Mat4::Zero()};
      for (size_t e = 0; e < n; ++e) {
        const int k = cover[e];
        const Eigen::Vector3d d = x - kernels.centres().row(k).transpose();
        const double a = kernels.radii()(k), r = d.norm();
        phi[e] = options.window.value(r / a);
        dphi[e] = r > 0 ? Eigen::Vector3d(options.window.derivative(r / a) / (a * r) * d) : Eigen::Vector3d::Zero();
        H[e] << 1.0, d * inv_a;
        const Mat4 HHt = H[e] * H[e].transpose();
        M.noalias() += phi[e] * HHt;
        if (options.with_gradients)
          for (int c = 0; c < 3; ++c) dM[size_t(c)].noalias() += dphi[e](c) * HHt;
      }
      if (options.with_gradients) {
        const Vec4 first = M.col(0) * inv_a;
        for (int c = 0; c < 3; ++c) {
          dM[size_t(c)].row(c + 1) += first.transpose();
          dM[size_t(c)].col(c + 1) += first;
        }
      }
      Eigen::SelfAdjointEigenSolver<Mat4> eig(M, Eigen::EigenvaluesOnly);
      const double lo = eig.eigenvalues()(0), hi = eig.eigenvalues()(3);
      const double cond = lo > 0 ? hi / lo : std::numeric_limits<double>::infinity();
      condition[size_t(p)] = cond;
      if (!(cond <= options.max_condition)) continue;
      const Eigen::LDLT<Mat4> ldlt(M);
      const Vec4 b = ldlt.solve(Vec4::UnitX());  // M^{-1} H(0)
      std::array<Vec4, 3> db;
      if (options.with_gradients)
        for (int c = 0; c < 3; ++c) db[size_t(c)] = -ldlt.solve(dM[size_t(c)] * b);
      for (size_t e = 0; e < n; ++e) {
        const double bh = b.dot(H[e]);
        out.value[o + e] = bh * phi[e];
        if (options.with_gradients) {
          Eigen::Vector3d g;
          for (int c = 0; c < 3; ++c) g(c) = db[size_t(c)].dot(H[e]) * phi[e] + b(c + 1) * inv_a * phi[e] + bh * dphi[e](c);
          out.gradient[o + e] = g;
        }
      }
    }
  });

  MomentStats worst;
  worst.min_covering = std::numeric_limits<int>::max();
  for (long p = 0; p < P; ++p) {
    worst.min_covering = std::min(worst.min_covering, covering_count[size_t(p)]);
    if (!(condition[size_t(p)] <= worst.max_condition)) {
      worst.max_condition = condition[size_t(p)];
      worst.worst_point = p;
      worst.worst_position = points.row(p).transpose();
    }
  }
  if (P == 0) worst.min_covering = 0;
  if (stats) *stats = worst;
  if (failed) {
    failed->assign(size_t(P), 0);
    for (long p = 0; p < P; ++p) (*failed)[size_t(p)] = !(condition[size_t(p)] <= options.max_condition);
    return out;
  }
  if (P > 0 && !(worst.max_condition <= options.max_condition)) {
    std::ostringstream msg;
    const Eigen::Vector3d& w = worst.worst_position;
    msg << "RKPM moment matrix is singular or ill-conditioned at point " << worst.worst_point << " ("
        << w.x() << ", " << w.y() << ", " << w.z() << "): condition number " << worst.max_condition
        << " (limit " << options.max_condition << "), covered by " << covering_count[size_t(worst.worst_point)]
        << " kernels (at least 4 non-coplanar ones are needed); increase kernel.radius or decrease kernel.spacing";
    throw Error(msg.str());
  }

  return out;
}

}  // namespace freeform::rkpm
