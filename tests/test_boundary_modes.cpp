#include "test_support.hpp"

using namespace freeform;

namespace {
modes::ModeSet twist_modes(int m) {
  modes::BuildSettings s;
  s.input = "box:3x1x1";
  s.modes = m;
  s.kernel_spacing = 0.25;
  s.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.1)};
  s.driven_regions = {geometry::Region::half_space({-1, 0, 0}, -2.9)};
  return modes::build_modes(s);
}
}  // namespace

TEST(BoundaryModes, WeightsVanishOnHeldAndDrivenIsOneOnItsRegion) {
  const auto ms = twist_modes(8);
  ASSERT_EQ(ms.driven_weights.cols(), 1);
  const Points held = fft::random_points(100, {0, 0, 0}, {0.1, 1, 1}, 3);
  const Points driven = fft::random_points(100, {2.9, 0, 0}, {3, 1, 1}, 4);
  const auto wh = ms.basis.evaluate(held);
  const auto wd = ms.basis.evaluate(driven);
  EXPECT_EQ(wh.W.cwiseAbs().maxCoeff(), 0.0);  // exactly: s = 0 there
  EXPECT_LT((wd.W.col(8).array() - 1.0).abs().maxCoeff(), 1e-14);
  EXPECT_LT(wd.W.leftCols(8).cwiseAbs().maxCoeff(), 1e-14);
  // every eigenmode is free to move between the regions
  const Points middle = fft::random_points(50, {1, 0, 0}, {2, 1, 1}, 5);
  const auto wm = ms.basis.evaluate(middle);
  for (int j = 0; j < 8; ++j) EXPECT_GT(wm.W.col(j).cwiseAbs().maxCoeff(), 1e-3) << j;
  // no null space once the body is held
  EXPECT_GT(ms.eigen.eigenvalues(0), 0.0);
  EXPECT_LT(ms.eigen.orthonormality_error, 1e-10);
}

// the driven handle's weight is the discrete-harmonic completion: its Dirichlet energy is below
// that of the raw 0/1 profile b, and along the beam it is close to the 1-D harmonic (linear) ramp
TEST(BoundaryModes, DrivenWeightIsHarmonic) {
  const auto ms = twist_modes(4);
  const auto w = ms.basis.evaluate(ms.quadrature.points);
  double energy_w = 0, energy_b = 0;
  for (long q = 0; q < ms.quadrature.size(); ++q) {
    Eigen::Vector3d gb;
    ms.basis.regions.driven_profile(0, ms.quadrature.points.row(q).transpose(), &gb);
    energy_w += ms.quadrature.volumes(q) * w.gradient.block<1, 3>(q, 3 * 4).squaredNorm();
    energy_b += ms.quadrature.volumes(q) * gb.squaredNorm();
  }
  EXPECT_LT(energy_w, energy_b);
  // 1-D harmonic function between x = 0.1 (0) and x = 2.9 (1): (x - 0.1) / 2.8
  double worst = 0;
  for (long q = 0; q < ms.quadrature.size(); ++q) {
    const double x = ms.quadrature.points(q, 0);
    worst = std::max(worst, std::abs(w.W(q, 4) - (x - 0.1) / 2.8));
  }
  EXPECT_LT(worst, 0.02);
}

// the weights the build hands to the cubature fit are the evaluated ones to the bit: the fit of
// ffbuild (from the build's weights) and of ffsim (from an evaluation) are the same rule
TEST(BoundaryModes, BuildsWeightsAtTheQuadratureAreTheEvaluatedOnes) {
  modes::BuildSettings s;
  s.input = "box:3x1x1";
  s.modes = 6;
  s.kernel_spacing = 0.25;
  s.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.1)};
  s.driven_regions = {geometry::Region::half_space({-1, 0, 0}, -2.9)};
  modes::HandleWeights at_quadrature;
  const auto ms = modes::build_modes(s, &at_quadrature);
  const auto w = ms.basis.evaluate(ms.quadrature.points);
  ASSERT_EQ(at_quadrature.W.rows(), ms.quadrature.size());
  ASSERT_EQ(at_quadrature.W.cols(), 7);
  EXPECT_TRUE(at_quadrature.W == w.W);
  EXPECT_TRUE(at_quadrature.gradient == w.gradient);
  EXPECT_GT(at_quadrature.gradient.cwiseAbs().maxCoeff(), 0.1);
}

TEST(BoundaryModes, EvaluationReproducesStoredWeights) {
  const auto ms = twist_modes(6);
  const auto w = ms.basis.evaluate(ms.quadrature.points, -1, false);
  EXPECT_LT((w.W.leftCols(6) - ms.weights).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((w.W.rightCols(1) - ms.driven_weights).cwiseAbs().maxCoeff(), 1e-12);
}
