// Degenerate eigenspaces: found, and given a basis that depends on the geometry alone, so that a
// build's modes are the same whichever eigensolver (and so whichever rounding) produced them.
#include "test_support.hpp"

#include <random>

#include <Eigen/QR>

#include "freeform/assembly/weight_hessian.hpp"
#include "freeform/eigen/dense_eigen.hpp"
#include "freeform/modes/build_modes.hpp"
#include "freeform/modes/eigen_clusters.hpp"

using namespace freeform;

TEST(EigenClusters, FindsRunsOfEqualEigenvalues) {
  VectorX lambda(9);
  lambda << 1e-13, 3e-13, 1, 1 + 1e-9, 2, 3, 3 + 5e-6, 4, 4;
  const auto c = modes::find_eigen_clusters(lambda, 1.0);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0].begin, 0); EXPECT_EQ(c[0].end, 2);  // zero to rounding against the floor
  EXPECT_EQ(c[1].begin, 2); EXPECT_EQ(c[1].end, 4);
  EXPECT_EQ(c[2].begin, 7); EXPECT_EQ(c[2].end, 9);  // 3 and 3 + 5e-6 are distinct
}

// The rule's answer is a function of the eigenspace: any other orthonormal basis of a cluster,
// with any signs, comes back to the same vectors.
TEST(EigenClusters, ClusterBasisDoesNotDependOnTheBasisTheSolverReturned) {
  geometry::BoxSolid box(Eigen::Vector3d::Zero(), {2, 1, 1});  // square section: equal pairs
  const auto q = quadrature::build_grid_quadrature(box, {0.1, 4});
  const auto kernels = rkpm::grid_kernels(box.bounds(), 0.4, 2.5, 1);
  const auto basis = rkpm::evaluate_rkpm_basis(kernels, q.points);
  const VectorX wm = q.volumes * 1000.0;
  const auto mats = assembly::assemble_weight_space(basis, q.volumes * 3e6, wm);
  eigen::EigenResult r = eigen::solve_dense(mats.hessian, mats.mass, 14);
  const auto clusters = modes::find_eigen_clusters(r.eigenvalues, 1e-6 * r.eigenvalues(13));
  ASSERT_GE(clusters.size(), 2u);  // bending pairs of the square section, at least
  auto whole = clusters;
  if (whole.back().end == 14) whole.pop_back();
  const auto first = modes::fix_mode_bases(basis, q.points, wm, whole, mats.hessian, mats.mass, r);
  EXPECT_EQ(first.unresolved.size(), 0u);
  const MatrixX fixed = r.vectors;

  std::mt19937 rng(7);
  std::normal_distribution<double> n;
  for (const auto& c : whole) {
    MatrixX A(c.size(), c.size());
    for (long i = 0; i < A.size(); ++i) A.data()[i] = n(rng);
    const MatrixX Q = Eigen::HouseholderQR<MatrixX>(A).householderQ();
    r.vectors.middleCols(c.begin, c.size()) = (r.vectors.middleCols(c.begin, c.size()) * Q).eval();
  }
  for (long j = 0; j < r.vectors.cols(); j += 3) r.vectors.col(j) *= -1;
  modes::fix_mode_bases(basis, q.points, wm, whole, mats.hessian, mats.mass, r);
  EXPECT_LT((r.vectors - fixed).cwiseAbs().maxCoeff(), 1e-10 * fixed.cwiseAbs().maxCoeff());
  EXPECT_LT(r.residuals.maxCoeff(), 1e-10);
  EXPECT_LT(r.orthonormality_error, 1e-10);
}

// The beam of the accuracy table, built by LAPACK's dense solver and by ARPACK's shift-invert
// Lanczos: two arithmetics, which without the rule keep different mixes of the equal pair that
// m = 6 (bend, boundary-aware) and m = 16 (free) cut (measured: 1.7 in the sixth mode's weights).
TEST(EigenClusters, BeamModesAreTheSameWithEitherEigensolver) {
  for (const bool held : {true, false}) {
    modes::BuildSettings s;
    s.input = "box:5x1x1";
    s.material = {5e6, 0.45, 1000};
    s.modes = held ? 6 : 16;
    if (held) s.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.1)};
    s.eigensolver = modes::Eigensolver::Dense;
    const auto dense = modes::build_modes(s);
    s.eigensolver = modes::Eigensolver::Arpack;
    const auto arpack = modes::build_modes(s);
    ASSERT_EQ(dense.weights.cols(), s.modes);
    ASSERT_EQ(arpack.weights.cols(), s.modes);
    bool cut = false;
    for (const auto& w : dense.warnings) cut = cut || w.find("cuts a cluster") != std::string::npos;
    EXPECT_TRUE(cut) << "the case must cut a cluster to test anything";
    for (long j = 0; j < s.modes; ++j) {
      const double scale = dense.weights.col(j).cwiseAbs().maxCoeff();
      // measured 2.4e-12 (held) and 7.2e-9 (free, modes 5-7: a near pair 2.5e-5 apart)
      EXPECT_LT((dense.weights.col(j) - arpack.weights.col(j)).cwiseAbs().maxCoeff(), 1e-7 * scale)
          << (held ? "held" : "free") << " mode " << j;
      EXPECT_NEAR(dense.eigen.eigenvalues(j), arpack.eigen.eigenvalues(j), 1e-9 * dense.eigen.eigenvalues(s.modes - 1));
    }
  }
}
