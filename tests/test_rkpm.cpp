#include "test_support.hpp"

using namespace freeform;

namespace {
rkpm::KernelSet box_kernels(double h, double c) {
  geometry::AABB box;
  box.lo = Eigen::Vector3d::Zero();
  box.hi = Eigen::Vector3d(2, 1, 1);
  return rkpm::grid_kernels(box, h, c, 1);
}
}  // namespace

// sum_k Psi_k = 1 and sum_k Psi_k X_k = X at random points (METHOD.md section 2)
TEST(Rkpm, ReproducesConstantAndLinearFields) {
  const auto kernels = box_kernels(0.25, 2.5);
  const Points x = fft::random_points(500, {0, 0, 0}, {2, 1, 1});
  const auto basis = rkpm::evaluate_rkpm_basis(kernels, x);
  double worst_const = 0, worst_linear = 0, worst_grad_const = 0, worst_grad_linear = 0;
  for (long p = 0; p < x.rows(); ++p) {
    double s = 0;
    Eigen::Vector3d lin = Eigen::Vector3d::Zero(), gs = Eigen::Vector3d::Zero();
    Eigen::Matrix3d glin = Eigen::Matrix3d::Zero();
    for (long e = basis.row_start[p]; e < basis.row_start[p + 1]; ++e) {
      const Eigen::Vector3d xk = kernels.centres().row(basis.col[e]).transpose();
      s += basis.value[e];
      lin += basis.value[e] * xk;
      gs += basis.gradient[e];
      glin += xk * basis.gradient[e].transpose();
    }
    worst_const = std::max(worst_const, std::abs(s - 1));
    worst_linear = std::max(worst_linear, (lin - x.row(p).transpose()).norm());
    worst_grad_const = std::max(worst_grad_const, gs.norm());
    worst_grad_linear = std::max(worst_grad_linear, (glin - Eigen::Matrix3d::Identity()).norm());
  }
  EXPECT_LT(worst_const, 1e-10);
  EXPECT_LT(worst_linear, 1e-10);
  EXPECT_LT(worst_grad_const, 1e-9);
  EXPECT_LT(worst_grad_linear, 1e-9);
}

// gradients against central differences of the values
TEST(Rkpm, GradientsMatchFiniteDifferences) {
  const auto kernels = box_kernels(0.3, 2.5);
  const Points x = fft::random_points(40, {0.1, 0.1, 0.1}, {1.9, 0.9, 0.9}, 11);
  const auto basis = rkpm::evaluate_rkpm_basis(kernels, x);
  const double eps = 1e-6;
  double worst = 0, scale = 0;
  for (long p = 0; p < x.rows(); ++p) {
    for (int d = 0; d < 3; ++d) {
      Points xp = x.row(p), xm = x.row(p);
      xp(0, d) += eps;
      xm(0, d) -= eps;
      const SparseRowMatrix vp = rkpm::evaluate_rkpm_basis(kernels, xp).value_matrix();
      const SparseRowMatrix vm = rkpm::evaluate_rkpm_basis(kernels, xm).value_matrix();
      const Eigen::RowVectorXd fd = (Eigen::RowVectorXd(vp.row(0)) - Eigen::RowVectorXd(vm.row(0))) / (2 * eps);
      Eigen::RowVectorXd analytic = Eigen::RowVectorXd::Zero(kernels.size());
      for (long e = basis.row_start[p]; e < basis.row_start[p + 1]; ++e) analytic(basis.col[e]) = basis.gradient[e](d);
      worst = std::max(worst, (fd - analytic).cwiseAbs().maxCoeff());
      scale = std::max(scale, analytic.cwiseAbs().maxCoeff());
    }
  }
  ASSERT_GT(scale, 0.1);  // the tested quantity is not all zeros
  EXPECT_LT(worst, 1e-6 * scale);
}

TEST(Rkpm, WindowDerivativeMatchesFiniteDifference) {
  rkpm::GaussianWindow w;
  for (double q : {0.05, 0.3, 0.6, 0.9, 0.99}) {
    const double fd = (w.value(q + 1e-7) - w.value(q - 1e-7)) / 2e-7;
    EXPECT_NEAR(w.derivative(q), fd, 1e-6);
  }
  EXPECT_EQ(w.value(1.0), 0.0);
  EXPECT_EQ(w.derivative(1.0), 0.0);
  EXPECT_NEAR(w.value(0.999999), 0.0, 1e-10);
}

// a support radius too small for the spacing leaves points with < 4 covering kernels: refused
TEST(Rkpm, IllConditionedMomentMatrixIsReported) {
  const auto kernels = box_kernels(0.25, 0.6);
  const Points x = fft::random_points(200, {0, 0, 0}, {2, 1, 1});
  try {
    rkpm::evaluate_rkpm_basis(kernels, x);
    FAIL() << "expected freeform::Error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("moment matrix"), std::string::npos) << msg;
    EXPECT_NE(msg.find("kernel.radius"), std::string::npos) << msg;
  }
}

// the condition limit itself is enforced: a limit below the real condition number fails
TEST(Rkpm, ConditionLimitIsEnforced) {
  const auto kernels = box_kernels(0.25, 2.5);
  const Points x = fft::random_points(100, {0, 0, 0}, {2, 1, 1});
  rkpm::MomentStats stats;
  rkpm::evaluate_rkpm_basis(kernels, x, {}, &stats);
  ASSERT_GT(stats.max_condition, 1.0);
  rkpm::BasisOptions strict;
  strict.max_condition = 0.5 * stats.max_condition;
  EXPECT_THROW(rkpm::evaluate_rkpm_basis(kernels, x, strict), Error);
}
