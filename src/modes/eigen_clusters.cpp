// Degenerate eigenspaces and the reproducible basis rule (modes/eigen_clusters.hpp).
#include "freeform/modes/eigen_clusters.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace freeform::modes {
namespace {

// The coefficients of g and q: distinct, with no ratio a small rational, so that no symmetry of
// the body survives in them.
constexpr double kLinear[3] = {0.31, 0.53, 0.79};
constexpr double kQuadratic[3] = {1.0, 1.7, 2.9};
constexpr double kWave[3] = {1.37, 2.29, 3.11};
constexpr double kWavePhase = 0.71;

// The quadrature points in the unit box of the body: u_d = (x_d - c_d) / e_d.
Points unit_box_coordinates(const Points& x) {
  const Eigen::RowVector3d lo = x.colwise().minCoeff(), hi = x.colwise().maxCoeff();
  const Eigen::RowVector3d centre = 0.5 * (lo + hi);
  const Eigen::RowVector3d extent = (hi - lo).cwiseMax(1e-12 * (hi - lo).maxCoeff());
  Points u(x.rows(), 3);
  for (long p = 0; p < x.rows(); ++p) u.row(p) = (x.row(p) - centre).cwiseQuotient(extent);
  return u;
}

// Weight fields of the columns [begin, end) of C at the points: W = Psi C.
MatrixX weight_fields(const rkpm::BasisAtPoints& basis, const MatrixX& C, long begin, long end) {
  MatrixX W = MatrixX::Zero(basis.rows, end - begin);
  for (long p = 0; p < basis.rows; ++p)
    for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e)
      W.row(p) += basis.value[size_t(e)] * C.block(basis.col[size_t(e)], begin, 1, end - begin);
  return W;
}

}  // namespace

std::vector<EigenCluster> find_eigen_clusters(const VectorX& lambda, double floor) {
  std::vector<EigenCluster> clusters;
  auto same = [&](long a, long b) {
    return std::abs(lambda(a) - lambda(b)) <=
           kClusterTolerance * std::max({std::abs(lambda(a)), std::abs(lambda(b)), std::abs(floor)});
  };
  for (long j = 0; j + 1 < lambda.size();) {
    long end = j + 1;
    while (end < lambda.size() && same(end - 1, end)) ++end;
    if (end - j >= 2) clusters.push_back({j, end});
    j = end;
  }
  return clusters;
}

ClusterBasisReport fix_mode_bases(const rkpm::BasisAtPoints& basis, const Points& points, const VectorX& mass_weights,
                                  const std::vector<EigenCluster>& clusters, const SparseMatrix& Hw,
                                  const SparseMatrix& M, eigen::EigenResult& result) {
  ClusterBasisReport report;
  MatrixX& C = result.vectors;
  const Points u = unit_box_coordinates(points);
  VectorX g(u.rows()), q(u.rows());
  for (long p = 0; p < u.rows(); ++p) {
    double gp = 0, phase = kWavePhase;
    for (int d = 0; d < 3; ++d) {
      gp += kLinear[d] * u(p, d) + kQuadratic[d] * u(p, d) * u(p, d);
      phase += kWave[d] * u(p, d);
    }
    g(p) = mass_weights(p) * gp;
    q(p) = mass_weights(p) * std::sin(phase);
  }

  for (const EigenCluster& c : clusters) {
    const MatrixX W = weight_fields(basis, C, c.begin, c.end);
    MatrixX S = W.transpose() * g.asDiagonal() * W;
    S = 0.5 * (S + S.transpose()).eval();
    const Eigen::SelfAdjointEigenSolver<MatrixX> split(S);
    const VectorX& s = split.eigenvalues();  // ascending
    const double scale = s.cwiseAbs().maxCoeff();
    for (long i = 0; i + 1 < s.size(); ++i)
      if (s(i + 1) - s(i) <= 1e-8 * scale) {
        report.unresolved.push_back(c);
        break;
      }
    const MatrixX& Q = split.eigenvectors();
    C.middleCols(c.begin, c.size()) = (C.middleCols(c.begin, c.size()) * Q).eval();
    // Rayleigh quotients of the rotated vectors: sum_k Q_ki^2 lambda_k
    const VectorX lambda = result.eigenvalues.segment(c.begin, c.size());
    result.eigenvalues.segment(c.begin, c.size()) = Q.cwiseAbs2().transpose() * lambda;
    ++report.rotated_clusters;
  }

  // signs: <q, w_j> > 0, with <q, w_j> = sum_k C_kj (Psi^T q)_k
  VectorX Psi_q = VectorX::Zero(C.rows());
  for (long p = 0; p < basis.rows; ++p)
    for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e)
      Psi_q(basis.col[size_t(e)]) += basis.value[size_t(e)] * q(p);
  const VectorX projection = C.transpose() * Psi_q;
  for (long j = 0; j < C.cols(); ++j)
    if (projection(j) < 0) C.col(j) *= -1;
  // a sign flip leaves residuals and orthonormality as they were; a rotation does not
  if (report.rotated_clusters > 0) eigen::compute_residuals(Hw, M, result);
  return report;
}

}  // namespace freeform::modes
