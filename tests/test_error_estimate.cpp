// The a-posteriori error estimate (sim/error_estimate.hpp) and the m a scene chooses with it,
// each checked against an answer computed another way: the enlarged space solved from rest, a
// rigid motion the reduced space holds exactly, the full quadrature's answer. Its effectivity
// against the FEM is BeamAccuracy.ErrorEstimate... (test_accuracy.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "freeform/io/mode_file.hpp"
#include "freeform/io/trajectory_file.hpp"
#include "freeform/modes/build_modes.hpp"
#include "freeform/modes/enlarged_modes.hpp"
#include "freeform/scene/scene.hpp"
#include "freeform/sim/error_estimate.hpp"
#include "test_support.hpp"

namespace ff = freeform;
using ff::geometry::Region;

namespace {
const Region kHeld = Region::half_space(Eigen::Vector3d(1, 0, 0), 0.1);
const Region kDriven = Region::half_space(Eigen::Vector3d(-1, 0, 0), -1.9);

/// A 2 x 0.5 x 0.5 m cantilever at a coarse kernel spacing (about 400 kernels, 4000 points).
ff::modes::ModeSet small_beam(int m, bool held = true, bool driven = false) {
  ff::modes::BuildSettings s;
  s.input = "box:2x0.5x0.5";
  s.modes = m;
  s.material = {1e6, 0.45, 1000};
  s.kernel_spacing = 0.2;
  if (held) s.held_regions = {kHeld};
  if (driven) s.driven_regions = {kDriven};
  return ff::modes::build_modes(s);
}

ff::sim::SimulatorOptions static_options(bool gravity = true) {
  ff::sim::SimulatorOptions opt;
  opt.is_static = true;
  opt.gravity = gravity ? Eigen::Vector3d(0, -9.81, 0) : Eigen::Vector3d::Zero();
  return opt;
}

void solve(ff::sim::Simulator& sim, int steps = 4) {
  for (int s = 1; s <= steps; ++s) ASSERT_TRUE(sim.solve_static(double(s) / steps).converged);
}

/// The estimate of `reduced`'s answer (m of file's modes) with an enlarged space of `total` modes.
ff::sim::ErrorEstimate estimate(const ff::modes::ModeSet& file, const ff::sim::Simulator& reduced, long total,
                                const ff::sim::SimulatorOptions& opt, double tolerance = 5e-6, bool held = true) {
  const long m = reduced.modes_used();
  ff::sim::ErrorEstimateSettings settings;
  settings.tolerance = tolerance;
  ff::sim::StaticErrorEstimator est(ff::modes::enlarged_mode_set(file, m, ff::modes::rebuild_with_modes(file, total), total), m, opt,
                                    settings);
  if (held) EXPECT_TRUE(est.enlarged().add_held(kHeld));
  return est.estimate(reduced, 1.0, fft::random_points(200, {0, 0, 0}, {2, 0.5, 0.5}));
}
}  // namespace

TEST(ErrorEstimate, EnlargedSpaceStartsWithTheFilesModes) {
  const ff::modes::ModeSet file = small_beam(6);
  const ff::modes::ModeSet more = ff::modes::rebuild_with_modes(file, 12);
  const ff::modes::ModeSet big = ff::modes::enlarged_mode_set(file, 4, more, 12);
  ASSERT_EQ(big.basis.modes(), 12);
  EXPECT_EQ((big.basis.coefficients.leftCols(4) - file.basis.coefficients.leftCols(4)).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((big.basis.coefficients.rightCols(8) - more.basis.coefficients.middleCols(4, 8)).cwiseAbs().maxCoeff(), 0.0);
  // the rebuild is the file's build again: its first modes are the file's to rounding
  EXPECT_LT((more.basis.coefficients.leftCols(6) - file.basis.coefficients).cwiseAbs().maxCoeff(),
            1e-8 * file.basis.coefficients.cwiseAbs().maxCoeff());
  EXPECT_TRUE(big.cubature.empty());
  EXPECT_EQ(big.pressure.size(), ff::modes::with_degree(file.pressure, ff::modes::default_pressure_degree(12)).size());
}

// the estimate is the difference to the enlarged space's own answer: the same answer as that
// space solved from rest through the load steps (another path to the same minimum)
TEST(ErrorEstimate, IsTheEnlargedSpacesOwnAnswer) {
  const ff::modes::ModeSet file = small_beam(12);
  const auto opt = static_options();
  ff::sim::SimulatorOptions opt4 = opt, opt12 = opt;
  opt4.use_modes = 4;
  ff::sim::Simulator reduced(file, opt4), full(file, opt12);
  ASSERT_TRUE(reduced.add_held(kHeld));
  ASSERT_TRUE(full.add_held(kHeld));
  solve(reduced);
  solve(full);
  const ff::sim::ErrorEstimate e = estimate(file, reduced, 12, opt, 1e-10);
  EXPECT_EQ(e.modes, 4);
  EXPECT_EQ(e.enlarged_modes, 12);
  EXPECT_TRUE(e.converged);
  const ff::Points probes = fft::random_points(200, {0, 0, 0}, {2, 0.5, 0.5});
  const ff::Points truth = full.skin(probes).positions(full.state()) - reduced.skin(probes).positions(reduced.state());
  ASSERT_GT(truth.cwiseAbs().maxCoeff(), 1e-4);  // 4 modes are far from 12's answer
  EXPECT_LT((e.probe_error - truth).cwiseAbs().maxCoeff(), 1e-6 * truth.cwiseAbs().maxCoeff());
  const ff::sim::ErrorMetrics direct = ff::sim::compare_positions(reduced.skin(probes).positions(reduced.state()),
                                                                  full.skin(probes).positions(full.state()), reduced.length());
  EXPECT_NEAR(e.probes.normalized_mse, direct.normalized_mse, 1e-5 * direct.normalized_mse);
  EXPECT_GT(e.body.normalized_mse, 0.0);
}

// with finer kernels the enlarged space is the file's modes followed by a finer build's: the
// weights of its first m handles are the file's, the others the finer build's, and its answer
// reached from the reduced one is its answer from rest
TEST(ErrorEstimate, FinerKernelsFollowTheFilesModes) {
  const ff::modes::ModeSet file = small_beam(8);
  const ff::modes::ModeSet finer = ff::modes::rebuild_with_modes(file, 8, 1.5);
  ASSERT_GT(finer.basis.kernels.size(), 3 * file.basis.kernels.size() / 2);  // 854 against 464
  const ff::modes::ModeSet big = ff::modes::enlarged_mode_set(file, 4, finer, 12);
  ASSERT_EQ(big.basis.modes(), 12);
  const ff::Points X = fft::random_points(300, {0, 0, 0}, {2, 0.5, 0.5});
  const ff::modes::HandleWeights w = big.basis.evaluate(X), wf = file.basis.evaluate(X, 4), wn = finer.basis.evaluate(X, 8);
  EXPECT_EQ((w.W.leftCols(4) - wf.W).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((w.gradient.leftCols(12) - wf.gradient).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((w.W.rightCols(8) - wn.W).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((w.gradient.rightCols(24) - wn.gradient).cwiseAbs().maxCoeff(), 0.0);
  // the weights stored at the quadrature are the evaluated ones (the body figure uses them)
  const ff::modes::HandleWeights at_q = big.basis.evaluate(big.quadrature.points, -1, false);
  EXPECT_LT((at_q.W.leftCols(12) - big.weights).cwiseAbs().maxCoeff(), 1e-12);

  const auto opt = static_options();
  ff::sim::SimulatorOptions o4 = opt;
  o4.use_modes = 4;
  ff::sim::Simulator reduced(file, o4);
  ff::sim::SimulatorOptions full_options = opt;
  full_options.cubature = ff::sim::CubatureMethod::Full;
  ff::sim::Simulator direct(big, full_options);
  ASSERT_TRUE(reduced.add_held(kHeld));
  ASSERT_TRUE(direct.add_held(kHeld));
  solve(reduced);
  solve(direct);
  ff::sim::ErrorEstimateSettings settings;
  settings.tolerance = 1e-10;
  ff::sim::StaticErrorEstimator est(big, 4, opt, settings);
  ASSERT_TRUE(est.enlarged().add_held(kHeld));
  const ff::sim::ErrorEstimate e = est.estimate(reduced, 1.0, X);
  const ff::Points truth = direct.skin(X).positions(direct.state()) - reduced.skin(X).positions(reduced.state());
  ASSERT_GT(truth.cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((e.probe_error - truth).cwiseAbs().maxCoeff(), 1e-6 * truth.cwiseAbs().maxCoeff());
}

// a case built so that the reduced space holds the answer: the driven end moved rigidly with no
// other load or support moves the whole body rigidly, which the driven handle alone represents
TEST(ErrorEstimate, ZeroWhenTheReducedSpaceHoldsTheAnswer) {
  const ff::modes::ModeSet file = small_beam(6, false, true);
  const auto opt = static_options(false);
  ff::geometry::RigidMotion motion;
  motion.axis = Eigen::Vector3d(0, 1, 1).normalized();
  motion.center = Eigen::Vector3d(1, 0.25, 0.25);
  motion.angle = 0.4;
  motion.offset = Eigen::Vector3d(0.1, -0.2, 0.05);
  ff::sim::Simulator reduced(file, opt);
  ASSERT_TRUE(reduced.add_driven(kDriven, motion).second);
  solve(reduced);
  ff::sim::StaticErrorEstimator est = ff::sim::make_error_estimator(file, 6, opt);  // 6 modes and 18 of finer kernels
  ASSERT_EQ(est.enlarged().modes_used(), 24);
  ASSERT_TRUE(est.enlarged().add_driven(kDriven, motion).second);
  const ff::sim::ErrorEstimate e = est.estimate(reduced, 1.0, fft::random_points(200, {0, 0, 0}, {2, 0.5, 0.5}));
  EXPECT_LT(e.probes.normalized_max, 1e-12);
  EXPECT_LT(e.body.normalized_max, 1e-12);
  // and the answer is the rigid motion (the estimate has nothing to add because there is nothing)
  const ff::Points X = fft::random_points(50, {0, 0, 0}, {2, 0.5, 0.5});
  const ff::Points x = reduced.skin(X).positions(reduced.state());
  const auto [R, t] = motion.at(1.0, true);
  for (long i = 0; i < X.rows(); ++i) EXPECT_LT((x.row(i).transpose() - (R * X.row(i).transpose() + t)).norm(), 1e-9);
}

TEST(ErrorEstimate, FallsAsModesGrow) {
  const ff::modes::ModeSet file = small_beam(16);
  const auto opt = static_options();
  double last = INFINITY;
  for (long m : {4, 8, 16}) {
    ff::sim::SimulatorOptions o = opt;
    o.use_modes = m;
    ff::sim::Simulator reduced(file, o);
    ASSERT_TRUE(reduced.add_held(kHeld));
    solve(reduced);
    const ff::sim::ErrorEstimate e = estimate(file, reduced, 2 * m, opt);
    EXPECT_LT(e.body.normalized_mse, last) << "m = " << m;
    last = e.body.normalized_mse;
  }
}

// a cubature that misses the energy moves the answer, and the estimate (on the full quadrature) says so
TEST(ErrorEstimate, FlagsAPoorCubature) {
  const ff::modes::ModeSet file = small_beam(8);
  auto opt = static_options();
  ff::sim::Simulator good(file, opt);
  opt.cubature = ff::sim::CubatureMethod::Grid;
  opt.cubature_points = 300;
  ff::sim::Simulator poor(file, opt);
  for (ff::sim::Simulator* s : {&good, &poor}) {
    ASSERT_TRUE(s->add_held(kHeld));
    solve(*s);
  }
  const ff::sim::ErrorEstimate eg = estimate(file, good, 16, static_options()), ep = estimate(file, poor, 16, opt);
  // the poor rule's answer is far from the full quadrature's, and its estimate is that far
  const ff::Points X = fft::random_points(200, {0, 0, 0}, {2, 0.5, 0.5});
  const ff::sim::ErrorMetrics apart =
      ff::sim::compare_positions(good.skin(X).positions(good.state()), poor.skin(X).positions(poor.state()), good.length());
  ASSERT_GT(apart.normalized_mse, 10 * eg.probes.normalized_mse);
  EXPECT_GT(ep.probes.normalized_mse, 10 * eg.probes.normalized_mse);
  EXPECT_GT(ep.probes.normalized_mse, 0.5 * apart.normalized_mse);
}

// ffsim: the estimate in the trajectory, the m a target chooses, and the refusals
TEST(ErrorEstimate, SceneChoosesTheFewestModesThatMeetTheTarget) {
  fft::TempDir dir;
  const ff::modes::ModeSet file = small_beam(12);
  ff::io::write_mode_file(file, dir.file("beam.h5"));
  // the estimates of m = 4, 6, 8 (the ladder's first) through the library, and a target the
  // first of them below all before it meets
  const std::vector<long> ladder = {4, 6, 8};
  std::vector<double> at;
  for (long m : ladder) {
    ff::sim::SimulatorOptions o = static_options();
    o.use_modes = m;
    ff::sim::Simulator reduced(file, o);
    ASSERT_TRUE(reduced.add_held(kHeld));
    solve(reduced);
    ff::sim::StaticErrorEstimator est = ff::sim::make_error_estimator(file, m, static_options());  // the scene's defaults
    ASSERT_TRUE(est.enlarged().add_held(kHeld));
    at.push_back(est.estimate(reduced, 1.0, ff::Points(0, 3)).body.normalized_mse);
  }
  size_t pick = 1;
  while (pick < ladder.size() && at[pick] >= *std::min_element(at.begin(), at.begin() + long(pick))) ++pick;
  ASSERT_LT(pick, ladder.size()) << "the estimates of m = 4, 6, 8 do not fall";
  const double target = at[pick] * (1 + 1e-6);
  auto scene = [&](const std::string& estimate) {
    return R"({"integrator": "static", "load_steps": 4, "estimate": )" + estimate + R"(,
      "objects": [{"modes": "beam.h5", "boundary": [{"type": "held", "region": {"type": "half_space", "normal": [1, 0, 0], "offset": 0.1}}]}],
      "output": {"mesh_format": "none", "vtu": false}})";
  };
  char target_text[32];
  std::snprintf(target_text, sizeof target_text, "%.6e", target);
  {
    const ff::scene::Scene s = ff::scene::parse_scene(scene(std::string(R"({"target_mse": )") + target_text + "}"), dir.path.string(), "s.json");
    ff::scene::run_scene(s, dir.file("out"));
    const ff::io::Trajectory t = ff::io::read_trajectory(dir.file("out/trajectory.h5"));
    ASSERT_EQ(t.error_estimate.rows(), 5);
    EXPECT_TRUE(std::isnan(t.error_estimate(0, 4)));
    const long chosen = ladder[pick];  // the m before it miss the target
    EXPECT_EQ(t.error_estimate(4, 0), double(chosen));
    EXPECT_NEAR(t.error_estimate(4, 4), at[pick], 1e-5 * at[pick]);
    EXPECT_EQ(t.z.cols(), 12 * chosen);
    EXPECT_NE(t.modes_choice.find("chose m = " + std::to_string(chosen)), std::string::npos) << t.modes_choice;
  }
  // a target no m of the file meets is refused, saying what the modes reach
  try {
    ff::scene::run_scene(ff::scene::parse_scene(scene(R"({"target_mse": 1e-30})"), dir.path.string(), "s.json"), dir.file("out2"));
    ADD_FAILURE() << "an unreachable target was accepted";
  } catch (const ff::Error& e) {
    EXPECT_NE(std::string(e.what()).find("no m of the mode file's 12 modes meets"), std::string::npos) << e.what();
  }
  // an input that is gone (the rebuild needs it) is refused before the solve, naming it
  {
    const std::string mesh = dir.file("spot.obj");
    std::filesystem::copy_file(std::string(FREEFORM_SOURCE_DIR) + "/data/meshes/spot.obj", mesh);
    ff::modes::BuildSettings b;
    b.input = mesh;
    b.modes = 4;
    b.kernel_spacing = 0.3;
    ff::io::write_mode_file(ff::modes::build_modes(b), dir.file("spot.h5"));
    std::filesystem::remove(mesh);
    const std::string text = R"({"integrator": "static", "load_steps": 2, "estimate": {"enabled": true},
      "objects": [{"modes": "spot.h5", "boundary": [{"type": "held", "region": {"type": "half_space", "normal": [0, 1, 0], "offset": -0.5}}]}],
      "output": {"mesh_format": "none", "vtu": false}})";
    try {
      ff::scene::run_scene(ff::scene::parse_scene(text, dir.path.string(), "s.json"), dir.file("out3"));
      ADD_FAILURE() << "a missing input was accepted";
    } catch (const ff::Error& e) {
      EXPECT_NE(std::string(e.what()).find("spot.obj', which is not found"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(dir.file("out3/trajectory.h5")));
  }
  // the estimate is for static answers, and the target and use_modes both choose m
  auto refused = [&](const std::string& text) {
    try {
      ff::scene::parse_scene(text, dir.path.string(), "s.json");
    } catch (const ff::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(refused(R"({"estimate": {"enabled": true}, "objects": [{"modes": "beam.h5"}]})").find("estimate.enabled works on static scenes"),
            std::string::npos);
  EXPECT_NE(refused(R"({"integrator": "static", "estimate": {"target_mse": 1e-5}, "objects": [{"modes": "beam.h5", "use_modes": 4}]})")
                .find("use_modes and estimate.target_mse"),
            std::string::npos);
  EXPECT_NE(refused(R"({"integrator": "static", "estimate": {"modes_factor": 0.5}, "objects": [{"modes": "beam.h5"}]})")
                .find("estimate.modes_factor"),
            std::string::npos);
}
