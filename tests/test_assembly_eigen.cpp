#include "test_support.hpp"

#include <Eigen/Eigenvalues>

#include "freeform/assembly/weight_hessian.hpp"
#include "freeform/eigen/arpack_shift_invert.hpp"
#include "freeform/eigen/dense_eigen.hpp"
#include "freeform/modes/eigen_clusters.hpp"

using namespace freeform;

namespace {
struct Problem {
  assembly::WeightSpaceMatrices mats;
  double wave_speed2 = 0;  // (lambda + 4 mu) / rho
};

Problem assemble_box(const Eigen::Vector3d& size, double h, double E = 1e6, double nu = 0.3) {
  geometry::BoxSolid box(Eigen::Vector3d::Zero(), size);
  const auto q = quadrature::build_grid_quadrature(box, {h / 4, 4});
  material::Material m{E, nu, 1000};
  const auto kernels = rkpm::grid_kernels(box.bounds(), h, 2.5, 1);
  const auto basis = rkpm::evaluate_rkpm_basis(kernels, q.points);
  const VectorX wh = q.volumes * (m.lambda() + 4 * m.mu()), wm = q.volumes * m.density;
  return {assembly::assemble_weight_space(basis, wh, wm), (m.lambda() + 4 * m.mu()) / m.density};
}

std::vector<double> neumann_box_eigenvalues(const Eigen::Vector3d& L, double c2, int count) {
  std::vector<double> v;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j)
      for (int k = 0; k < 10; ++k)
        v.push_back(c2 * M_PI * M_PI * (i * i / (L.x() * L.x()) + j * j / (L.y() * L.y()) + k * k / (L.z() * L.z())));
  std::sort(v.begin(), v.end());
  v.resize(size_t(count));
  return v;
}
}  // namespace

TEST(Assembly, HessianSymmetricPsdWithConstantNullSpace) {
  const auto p = assemble_box({2, 1.1, 0.9}, 0.4);
  const MatrixX H = p.mats.hessian, M = p.mats.mass;
  const double scale = H.cwiseAbs().maxCoeff();
  ASSERT_GT(scale, 0);
  EXPECT_LT((H - H.transpose()).cwiseAbs().maxCoeff(), 1e-12 * scale);
  EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-12 * M.cwiseAbs().maxCoeff());
  const VectorX ones = VectorX::Ones(H.rows());
  EXPECT_LT((H * ones).cwiseAbs().maxCoeff(), 1e-10 * scale);
  Eigen::SelfAdjointEigenSolver<MatrixX> eh(H), em(M);
  EXPECT_GT(eh.eigenvalues().minCoeff(), -1e-10 * scale);
  EXPECT_GT(em.eigenvalues().minCoeff(), 0.0);
  // total mass: 1^T M 1 = rho V (partition of unity)
  EXPECT_NEAR(ones.dot(M * ones), 1000 * 2 * 1.1 * 0.9, 1e-8 * 1980);
}

// a dense Hessian from the definition Hw_ij = sum_q w_q gradPsi_i . gradPsi_j (independent of the gather assembly)
TEST(Assembly, MatchesDenseDefinition) {
  geometry::BoxSolid box(Eigen::Vector3d::Zero(), {1.2, 0.8, 0.6});
  const auto q = quadrature::build_grid_quadrature(box, {0.1, 4});
  const auto kernels = rkpm::grid_kernels(box.bounds(), 0.4, 2.5, 1);
  const auto basis = rkpm::evaluate_rkpm_basis(kernels, q.points);
  const VectorX wh = q.volumes * 3.0, wm = q.volumes * 2.0;
  const auto mats = assembly::assemble_weight_space(basis, wh, wm);
  const long K = kernels.size();
  MatrixX Psi = MatrixX::Zero(q.size(), K);
  std::array<MatrixX, 3> G{MatrixX::Zero(q.size(), K), MatrixX::Zero(q.size(), K), MatrixX::Zero(q.size(), K)};
  for (long p = 0; p < q.size(); ++p)
    for (long e = basis.row_start[p]; e < basis.row_start[p + 1]; ++e) {
      Psi(p, basis.col[e]) = basis.value[e];
      for (int d = 0; d < 3; ++d) G[d](p, basis.col[e]) = basis.gradient[e](d);
    }
  MatrixX H = MatrixX::Zero(K, K);
  for (int d = 0; d < 3; ++d) H += G[d].transpose() * wh.asDiagonal() * G[d];
  const MatrixX M = Psi.transpose() * wm.asDiagonal() * Psi;
  EXPECT_LT((MatrixX(mats.hessian) - H).cwiseAbs().maxCoeff(), 1e-12 * H.cwiseAbs().maxCoeff());
  EXPECT_LT((MatrixX(mats.mass) - M).cwiseAbs().maxCoeff(), 1e-12 * M.cwiseAbs().maxCoeff());
}

TEST(Eigen, ArpackMatchesDenseSolver) {
  const auto p = assemble_box({2, 1.1, 0.9}, 0.4);
  const int m = 12;
  const auto dense = eigen::solve_dense(p.mats.hessian, p.mats.mass, m);
  const auto arpack = eigen::solve_arpack_shift_invert(p.mats.hessian, p.mats.mass, m, -0.01 * p.wave_speed2);
  const double top = dense.eigenvalues(m - 1);
  for (int j = 0; j < m; ++j) {
    // relative to the eigenvalue, with a floor of 1e-12 of the spectrum for the zero eigenvalue
    EXPECT_NEAR(arpack.eigenvalues(j), dense.eigenvalues(j), 1e-8 * std::max(std::abs(dense.eigenvalues(j)), 1e-4 * top)) << j;
    // up to sign (both are sign-normalised, but compare |<u, M v>| = 1 to be robust)
    const double overlap = std::abs(arpack.vectors.col(j).dot(p.mats.mass * dense.vectors.col(j)));
    const bool isolated = (j == 0 || dense.eigenvalues(j) - dense.eigenvalues(j - 1) > 1e-6 * top) &&
                          (j == m - 1 || dense.eigenvalues(j + 1) - dense.eigenvalues(j) > 1e-6 * top);
    if (isolated) EXPECT_NEAR(overlap, 1.0, 1e-8) << j;
  }
  EXPECT_LT(arpack.orthonormality_error, 1e-10);
  EXPECT_LT(dense.orthonormality_error, 1e-10);
  EXPECT_LT(arpack.residuals.maxCoeff(), 1e-10);
  // the constant mode: Hw 1 = 0 to rounding (the basis reproduces constants), so its eigenvalue
  // is rounding against the first nonzero one (not against the spectrum's top), and its vector
  // is the M-normalised constant
  EXPECT_NEAR(arpack.eigenvalues(0), 0.0, 1e-12 * dense.eigenvalues(1));  // measured 1.6e-16
  const VectorX ones = VectorX::Ones(p.mats.mass.rows());
  const VectorX constant = ones / std::sqrt(ones.dot(p.mats.mass * ones));
  EXPECT_NEAR(std::abs(arpack.vectors.col(0).dot(p.mats.mass * constant)), 1.0, 1e-9);
}

// eigenvalues converge to the analytic Neumann values of the box Laplacian as h_k shrinks
TEST(Eigen, EigenvaluesConvergeToAnalyticUnderRefinement) {
  const Eigen::Vector3d L(2, 1.1, 0.9);
  std::vector<double> errors;
  for (double h : {0.5, 0.3, 0.18}) {
    const auto p = assemble_box(L, h);
    const auto r = eigen::solve_arpack_shift_invert(p.mats.hessian, p.mats.mass, 8, -0.01 * p.wave_speed2);
    const auto exact = neumann_box_eigenvalues(L, p.wave_speed2, 8);
    double worst = 0;
    for (int j = 1; j < 8; ++j) worst = std::max(worst, std::abs(r.eigenvalues(j) - exact[size_t(j)]) / exact[size_t(j)]);
    errors.push_back(worst);
  }
  EXPECT_LT(errors[1], errors[0]);
  EXPECT_LT(errors[2], errors[1]);
  EXPECT_LT(errors[2], 1e-3);
}

TEST(Eigen, TooManyModesIsAnError) {
  const auto p = assemble_box({1, 1, 1}, 0.5);
  EXPECT_THROW(eigen::solve_arpack_shift_invert(p.mats.hessian, p.mats.mass, int(p.mats.hessian.rows()), -1.0), Error);
  EXPECT_THROW(eigen::solve_dense(p.mats.hessian, p.mats.mass, int(p.mats.hessian.rows()) + 1), Error);
}

// whole pipeline: modes M-orthonormal, the first one constant, material-aware modes differ
TEST(BuildModes, FreeBoundaryPipeline) {
  modes::BuildSettings s;
  s.input = "box:2x1x1";
  s.modes = 10;
  s.kernel_spacing = 0.25;
  const auto ms = modes::build_modes(s);
  EXPECT_LT(ms.eigen.orthonormality_error, 1e-10);
  EXPECT_LT(ms.eigen.residuals.maxCoeff(), 1e-10);
  // constant first mode: weight = 1/sqrt(total mass) everywhere
  const double c = 1.0 / std::sqrt(1000.0 * 2.0);
  EXPECT_LT((ms.weights.col(0).array() - c).abs().maxCoeff(), 1e-8);
  // eigenvalues ascending, except within a cluster of equal ones (ordered by the cluster rule)
  const VectorX& lambda = ms.eigen.eigenvalues;
  for (long j = 1; j < lambda.size(); ++j)
    if (std::abs(lambda(j) - lambda(j - 1)) > modes::kClusterTolerance * lambda(j)) EXPECT_GE(lambda(j), lambda(j - 1)) << j;
  // W^T diag(rho V) W = I at the quadrature points too (the same quadrature as M)
  const MatrixX WtMW = ms.weights.transpose() * ms.materials.density.cwiseProduct(ms.quadrature.volumes).asDiagonal() * ms.weights;
  EXPECT_LT((WtMW - MatrixX::Identity(10, 10)).cwiseAbs().maxCoeff(), 1e-10);
}

// half soft, half 1000x stiffer: the stiff half moves almost rigidly in the first bending mode
TEST(BuildModes, MaterialAwareModes) {
  modes::BuildSettings s;
  s.input = "box:4x1x1";
  s.modes = 6;
  s.kernel_spacing = 0.25;
  s.material.youngs = 1e5;
  material::MaterialOverride stiff;
  stiff.region = geometry::Region::half_space({-1, 0, 0}, -2.0);  // x >= 2
  stiff.youngs = 1e8;
  s.material_overrides = {stiff};
  const auto ms = modes::build_modes(s);
  // the weight gradient energy of mode 1 concentrates in the soft half
  const auto w = ms.basis.evaluate(ms.quadrature.points, 2, true);
  double soft = 0, hard = 0;
  for (long q = 0; q < ms.quadrature.size(); ++q) {
    const double g2 = w.gradient.block<1, 3>(q, 3).squaredNorm() * ms.quadrature.volumes(q);
    (ms.quadrature.points(q, 0) < 2 ? soft : hard) += g2;
  }
  EXPECT_GT(soft, 100 * hard);
}
