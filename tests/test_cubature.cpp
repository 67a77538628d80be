// Fitted cubature (sim/nnls.hpp, sim/fitted_cubature.hpp): the NNLS against a brute-force
// enumeration, and the fitted rule against the full quadrature on states it was not fitted to.
#include "test_support.hpp"

#include <random>

#include "freeform/io/mode_file.hpp"
#include "freeform/sim/nnls.hpp"
#include "freeform/sim/simulator.hpp"

using namespace freeform;

// Lawson-Hanson against the exact answer: the best of all 2^n unconstrained solves on a
// support whose solution is non-negative (the NNLS optimum is one of them)
TEST(Nnls, LawsonHansonMatchesBruteForceEnumeration) {
  std::mt19937 gen(3);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 20; ++trial) {
    const long rows = 14, n = 8;
    Eigen::MatrixXd A(rows, n);
    Eigen::VectorXd b(rows);
    for (long i = 0; i < rows; ++i) {
      b(i) = normal(gen);
      for (long j = 0; j < n; ++j) A(i, j) = normal(gen);
    }
    double best = b.squaredNorm();
    for (int mask = 1; mask < (1 << n); ++mask) {
      std::vector<long> idx;
      for (long j = 0; j < n; ++j)
        if (mask & (1 << j)) idx.push_back(j);
      Eigen::MatrixXd As(rows, long(idx.size()));
      for (size_t k = 0; k < idx.size(); ++k) As.col(long(k)) = A.col(idx[k]);
      const Eigen::VectorXd xs = As.colPivHouseholderQr().solve(b);
      if (xs.minCoeff() < 0) continue;
      best = std::min(best, (As * xs - b).squaredNorm());
    }
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    sim::nnls_gram(A.transpose() * A, A.transpose() * b, x);
    EXPECT_GE(x.minCoeff(), 0.0);
    EXPECT_NEAR((A * x - b).squaredNorm(), best, 1e-9 * b.squaredNorm()) << "trial " << trial;
    // KKT: the gradient vanishes on the support and points outward elsewhere
    const Eigen::VectorXd g = A.transpose() * (A * x - b);
    for (long j = 0; j < n; ++j) {
      if (x(j) > 0) EXPECT_NEAR(g(j), 0.0, 1e-8 * b.norm());
      else EXPECT_GE(g(j), -1e-8 * b.norm());
    }
  }
}

// a target that is an exact sparse non-negative combination is reached, with positive weights
TEST(Nnls, GreedySelectionReachesTheToleranceWithPositiveWeights) {
  std::mt19937 gen(5);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const long rows = 60, cols = 500;
  Eigen::MatrixXf A(rows, cols);
  for (long i = 0; i < rows; ++i)
    for (long j = 0; j < cols; ++j) A(i, j) = u(gen);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(cols);
  for (long j : {3L, 77L, 150L, 222L, 301L, 499L}) w(j) = 0.5 + j / 500.0;
  const Eigen::VectorXd b = A.cast<double>() * w;
  const auto fit = sim::greedy_nnls(A, b, 1e-5, 200);
  EXPECT_LE(fit.relative_residual, 1e-5);
  EXPECT_GT(fit.weights.minCoeff(), 0.0);
  EXPECT_LT(long(fit.columns.size()), rows);
  Eigen::VectorXd r = b;
  for (size_t k = 0; k < fit.columns.size(); ++k) r -= fit.weights(long(k)) * A.col(fit.columns[k]).cast<double>();
  EXPECT_NEAR(r.norm() / b.norm(), fit.relative_residual, 1e-9);
}

// The passive set's Cholesky factor is updated as columns join and leave; on a problem where
// many leave (more columns than rows, correlated columns) the answer must still satisfy the
// KKT conditions checked with the dense A, and a fresh factorisation of its support must agree.
TEST(Nnls, UpdatedFactorKeepsKktOnProblemsWithManyRemovals) {
  std::mt19937 gen(11);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 10; ++trial) {
    const long rows = 40, n = 120;
    Eigen::MatrixXd A(rows, n);
    for (long i = 0; i < rows; ++i)
      for (long j = 0; j < n; ++j) A(i, j) = normal(gen);
    for (long j = 1; j < n; j += 2) A.col(j) = 0.9 * A.col(j - 1) + 0.1 * A.col(j);  // close pairs
    Eigen::VectorXd b(rows);
    for (long i = 0; i < rows; ++i) b(i) = normal(gen);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    sim::nnls_gram(A.transpose() * A, A.transpose() * b, x);
    ASSERT_GE(x.minCoeff(), 0.0);
    const Eigen::VectorXd g = A.transpose() * (A * x - b);
    long support = 0;
    for (long j = 0; j < n; ++j) {
      if (x(j) > 0) {
        ++support;
        EXPECT_NEAR(g(j), 0.0, 1e-8 * b.norm()) << "trial " << trial << " column " << j;
      } else {
        EXPECT_GE(g(j), -1e-8 * b.norm()) << "trial " << trial << " column " << j;
      }
    }
    EXPECT_GT(support, 0);
    // the support's own least-squares solution, by a dense QR, is the NNLS solution there
    std::vector<long> idx;
    for (long j = 0; j < n; ++j)
      if (x(j) > 0) idx.push_back(j);
    Eigen::MatrixXd As(rows, long(idx.size()));
    for (size_t k = 0; k < idx.size(); ++k) As.col(long(k)) = A.col(idx[k]);
    const Eigen::VectorXd xs = As.colPivHouseholderQr().solve(b);
    for (size_t k = 0; k < idx.size(); ++k) EXPECT_NEAR(x(idx[k]), xs(long(k)), 1e-7 * (1 + xs.cwiseAbs().maxCoeff()));
  }
}

// A fit resumed with a tighter tolerance is the fit made with that tolerance from scratch: the
// cubature's overfit refinement continues the greedy fit instead of repeating it.
TEST(Nnls, ResumedGreedyFitEqualsAFreshFitAtTheTighterTolerance) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const long rows = 80, cols = 400;
  Eigen::MatrixXf A(rows, cols);
  for (long i = 0; i < rows; ++i)
    for (long j = 0; j < cols; ++j) A(i, j) = u(gen);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(cols);  // a positive combination of 60 columns
  for (long j = 0; j < cols; j += 7) w(j) = 0.5 + std::sin(double(j)) * std::sin(double(j));
  const Eigen::VectorXd b = A.cast<double>() * w;
  sim::GreedyNnls resumable(A, b);
  const auto coarse = resumable.fit(3e-2, 300);
  const auto resumed = resumable.fit(1e-4, 300);
  const auto fresh = sim::greedy_nnls(A, b, 1e-4, 300);
  EXPECT_LT(coarse.columns.size(), fresh.columns.size());
  EXPECT_EQ(resumed.residual_history, fresh.residual_history);
  ASSERT_EQ(resumed.columns, fresh.columns);
  for (long k = 0; k < fresh.weights.size(); ++k) EXPECT_NEAR(resumed.weights(k), fresh.weights(k), 1e-12 * fresh.weights.cwiseAbs().maxCoeff());
  EXPECT_DOUBLE_EQ(resumed.relative_residual, fresh.relative_residual);
}

namespace {
modes::ModeSet held_beam(int m) {
  modes::BuildSettings s;
  s.input = "box:2x0.5x0.5";
  s.modes = m;
  s.kernel_spacing = 0.125;
  s.material = {1e5, 0.4, 1000};
  s.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.05)};
  return modes::build_modes(s);
}
}  // namespace

// Static solves with cubature auto start each load step on the mode file's fitted rule and
// finish on the full quadrature with the fitted Hessian as the model: every load step ends at
// the full quadrature's answer (one-pass Newton, cubature "full") to the Newton tolerance, where
// the fitted rule alone is 1e-4 of the sag or more away.
TEST(FittedCubature, StaticSolveStartedOnTheStoredRuleEndsAtTheFullQuadraturesAnswer) {
  auto ms = held_beam(6);
  sim::store_fitted_cubature(ms);
  const auto held = geometry::Region::half_space({1, 0, 0}, 0.05);
  const Points probes = fft::random_points(200, {0, 0, 0}, {2, 0.5, 0.5}, 13);
  auto solve = [&](sim::CubatureMethod cubature, long* start_points) {
    sim::SimulatorOptions o;
    o.is_static = true;
    o.cubature = cubature;
    o.gravity = {0, -9.81, 0};
    sim::Simulator S(ms, o);
    EXPECT_TRUE(S.add_held(held));
    std::vector<Points> frames;
    for (int k = 1; k <= 3; ++k) {
      EXPECT_TRUE(S.solve_static(k / 3.0).converged) << option_name(cubature) << " load step " << k;
      frames.push_back(S.skin(probes).positions(S.state()));
    }
    *start_points = S.static_start_points();
    return frames;
  };
  long auto_points = 0, full_points = 0, fitted_points = 0;
  const auto two_pass = solve(sim::CubatureMethod::Auto, &auto_points), one_pass = solve(sim::CubatureMethod::Full, &full_points),
             fitted_only = solve(sim::CubatureMethod::Fitted, &fitted_points);
  EXPECT_EQ(auto_points, long(ms.cubature.source.size()));
  EXPECT_EQ(full_points, 0);
  for (size_t k = 0; k < one_pass.size(); ++k) {
    const double umax = (one_pass[k] - probes).rowwise().norm().maxCoeff();
    ASSERT_GT(umax, 0.01);
    EXPECT_LT((two_pass[k] - one_pass[k]).rowwise().norm().maxCoeff(), 1e-7 * umax) << "load step " << k + 1;
    EXPECT_GT((fitted_only[k] - one_pass[k]).rowwise().norm().maxCoeff(), 1e-4 * umax) << "load step " << k + 1;
  }
}

// The fitted rule against the full quadrature on a load it was not fitted to: the static sag
// under gravity, solved with each. The sag converges to the full quadrature's as the fit tolerance
// tightens, the energy there is close, and the rule sums nearly the body's volume with a
// fraction of the points.
TEST(FittedCubature, StaticSagConvergesToTheFullQuadratures) {
  const auto ms = held_beam(12);
  const auto held = geometry::Region::half_space({1, 0, 0}, 0.05);
  const Points probes = fft::random_points(200, {0, 0, 0}, {2, 0.5, 0.5}, 11);
  auto solve = [&](sim::SimulatorOptions o) {
    o.is_static = true;
    o.gravity = {0, -9.81, 0};
    auto S = std::make_unique<sim::Simulator>(ms, o);
    EXPECT_TRUE(S->add_held(held));
    for (int k = 1; k <= 4; ++k) EXPECT_TRUE(S->solve_static(k / 4.0).converged);
    const Points x = S->skin(probes).positions(S->state());
    const double e = S->elastic_energy();
    return std::tuple{x, e, std::move(S)};
  };
  sim::SimulatorOptions full;
  full.cubature = sim::CubatureMethod::Full;
  const auto [x_ref, e_ref, S_ref] = solve(full);
  const double umax = (x_ref - probes).rowwise().norm().maxCoeff();
  ASSERT_GT(umax, 0.05);

  std::vector<double> sag_error, energy_error;
  std::vector<long> points;
  for (double tol : {3e-2, 1e-2, 2e-3}) {
    sim::SimulatorOptions o;
    o.cubature = sim::CubatureMethod::Fitted;
    o.cubature_fit.tolerance = tol;
    const auto [x, e, S] = solve(o);
    ASSERT_TRUE(S->cubature().fitted);
    EXPECT_GT(S->cubature().weights.minCoeff(), 0.0);
    EXPECT_NEAR(S->cubature().weights.sum(), ms.quadrature.volumes.sum(), 0.02 * ms.quadrature.volumes.sum());
    EXPECT_LE(S->cubature_report().training_residual, tol);
    points.push_back(S->cubature().size());
    sag_error.push_back((x - x_ref).rowwise().norm().maxCoeff() / umax);
    energy_error.push_back(std::abs(e - e_ref) / e_ref);
  }
  for (size_t i = 0; i < points.size(); ++i)
    std::printf("fitted cubature: %ld points, sag error %.2e of the largest displacement, energy error %.2e\n", points[i],
                sag_error[i], energy_error[i]);
  EXPECT_LT(points.back(), ms.quadrature.size() / 4);
  EXPECT_LT(sag_error.back(), 1e-2);
  EXPECT_LT(sag_error.back(), sag_error.front());
  EXPECT_LT(energy_error.back(), 1e-2);
}

// ffbuild stores the rule; ffsim takes it from the file exactly when it would fit the same one
TEST(FittedCubature, StoredRuleIsReusedOnlyForTheModesAndSettingsItWasFittedFor) {
  // as ffbuild builds it: the fit takes the weights at the quadrature from the modes build
  modes::BuildSettings s;
  s.input = "box:2x0.5x0.5";
  s.modes = 8;
  s.kernel_spacing = 0.125;
  s.material = {1e5, 0.4, 1000};
  s.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.05)};
  const modes::ModeSet ms = pipeline::build(s);
  ASSERT_FALSE(ms.cubature.empty());
  const long fitted_points = long(ms.cubature.source.size());
  fft::TempDir dir;
  io::write_mode_file(ms, dir.file("m.h5"), "");
  const modes::ModeSet back = io::read_mode_file(dir.file("m.h5"));
  ASSERT_EQ(back.cubature.source, ms.cubature.source);
  ASSERT_EQ(back.cubature.weights, ms.cubature.weights);

  sim::SimulatorOptions o;  // dynamics, default cubature
  const sim::Simulator from_file(back, o);
  EXPECT_TRUE(from_file.cubature_report().from_mode_file);
  EXPECT_EQ(from_file.cubature().size(), fitted_points);
  // fitting afresh, with the basis evaluated at the quadrature, gives the same rule to the bit
  // (the fit is deterministic and the build's weights are the evaluated ones), so reuse changes nothing
  modes::ModeSet without = back;
  without.cubature = {};
  const sim::Simulator refit(without, o);
  EXPECT_FALSE(refit.cubature_report().from_mode_file);
  EXPECT_EQ(refit.cubature().source, from_file.cubature().source);
  EXPECT_EQ(refit.cubature().weights, from_file.cubature().weights);
  // other modes or other fit settings: fitted at load
  sim::SimulatorOptions fewer = o;
  fewer.use_modes = 6;
  EXPECT_FALSE(sim::Simulator(back, fewer).cubature_report().from_mode_file);
  sim::SimulatorOptions tighter = o;
  tighter.cubature_fit.tolerance = 1e-3;
  EXPECT_FALSE(sim::Simulator(back, tighter).cubature_report().from_mode_file);
}

// a rule that misses the forces is said (a warning and a note), whether fitted at load or
// taken from the mode file: ffbuild's rule for a sparse cloud's wrap stagnated at 0.87
TEST(FittedCubature, APoorRuleIsReportedWhetherFittedOrStored) {
  auto ms = held_beam(8);
  auto poor_note = [](const sim::Simulator& S) {
    for (const std::string& n : S.notes())
      if (n.find("fitted cubature") != std::string::npos) return true;
    return false;
  };
  sim::SimulatorOptions o;
  o.solver.volumetric = sim::VolumetricMode::Pointwise;  // four points cannot resolve a pressure space
  o.cubature_points = 4;              // far too few for 8 modes: the fit stops at its budget
  const sim::Simulator fresh(ms, o);
  ASSERT_GT(fresh.cubature_report().validation_residual, 10 * o.cubature_fit.tolerance);
  EXPECT_TRUE(poor_note(fresh));
  sim::SimulatorOptions fitted_only = o;
  fitted_only.cubature = sim::CubatureMethod::Fitted;
  const sim::Simulator poor(ms, fitted_only);
  ms.cubature.source = poor.cubature().source;
  ms.cubature.weights = poor.cubature().weights;
  ms.cubature.modes = 8;
  ms.cubature.tolerance = o.cubature_fit.tolerance;
  ms.cubature.training_residual = poor.cubature_report().training_residual;
  ms.cubature.validation_residual = poor.cubature_report().validation_residual;
  sim::SimulatorOptions from_file = o;
  from_file.cubature_points = 0;
  const sim::Simulator stored(ms, from_file);
  ASSERT_TRUE(stored.cubature_report().from_mode_file);
  EXPECT_TRUE(poor_note(stored));
  // cubature auto (the default) then integrates with the quadrature itself; "fitted" keeps the rule
  EXPECT_EQ(stored.cubature().size(), ms.quadrature.size());
  EXPECT_EQ(fresh.cubature().size(), ms.quadrature.size());
  sim::SimulatorOptions kept = from_file;
  kept.cubature = sim::CubatureMethod::Fitted;
  const sim::Simulator as_asked(ms, kept);
  EXPECT_EQ(as_asked.cubature().size(), long(ms.cubature.source.size()));
  EXPECT_TRUE(poor_note(as_asked));
  // a good rule says nothing
  EXPECT_FALSE(poor_note(sim::Simulator(held_beam(8), from_file)));
}

// a small body, where a fitted rule would keep a large share of the points, uses the quadrature
TEST(FittedCubature, SmallBodiesUseTheQuadratureItself) {
  modes::BuildSettings b;
  b.input = "box:1x1x1";
  b.modes = 4;
  b.kernel_spacing = 0.5;
  b.quad_spacing = 0.25;
  const auto ms = modes::build_modes(b);
  sim::SimulatorOptions o;
  const sim::Simulator S(ms, o);
  EXPECT_TRUE(S.cubature_report().full_quadrature);
  EXPECT_EQ(S.cubature().size(), ms.quadrature.size());
  EXPECT_EQ(S.cubature().weights, ms.quadrature.volumes);
}

// A rule fitted to too few poses meets the tolerance on them and not on fresh ones (the udon
// splat's stored rule: 4.6e-3 training, 3.6e-2 validation, its dynamics 10-20% off the full
// quadrature's); the fit then tightens its training tolerance until fresh poses are within 3x.
TEST(FittedCubature, ARuleFittedToItsPosesOnlyIsRefitted) {
  const auto ms = held_beam(8);
  sim::SimulatorOptions o;
  o.cubature = sim::CubatureMethod::Fitted;
  o.solver.volumetric = sim::VolumetricMode::Pointwise;
  o.cubature_fit.poses = 3;  // far fewer poses than directions: easy to fit, poor on others
  const sim::Simulator S(ms, o);
  const auto& r = S.cubature_report();
  std::printf("3 poses: %ld points, training %.2e, validation %.2e\n", r.points, r.training_residual, r.validation_residual);
  EXPECT_LE(r.training_residual, o.cubature_fit.tolerance);
  EXPECT_LE(r.validation_residual, 3 * o.cubature_fit.tolerance);  // kOverfitRatio
}
