// Accuracy regression on the paper's beam (EVALUATION.md): boundary-aware modes at the default
// build and simulation settings against the FEM reference, bend and twist at m = 16 and 32, and
// the bend at m = 40.
// CI settings are coarser than the benchmark's (FEM at 1/4 m instead of 1/10 m, 4 load steps
// instead of 8); the stored figures are what these settings measured when the test was
// written, with a 30% margin, so a change that costs accuracy fails. docs/accuracy.md has the
// full-setting table (scripts/beam_table.py).
#include <gtest/gtest.h>

#include <map>
#include <utility>

#include "freeform/fem/fem_solver.hpp"
#include "freeform/fem/tet_mesh.hpp"
#include "freeform/modes/build_modes.hpp"
#include "freeform/sim/error_estimate.hpp"
#include "freeform/sim/error_metrics.hpp"
#include "freeform/scene/scene.hpp"
#include "freeform/sim/simulator.hpp"

namespace ff = freeform;

namespace {
const ff::geometry::Region kHeld = ff::geometry::Region::half_space(Eigen::Vector3d(1, 0, 0), 0.1);
const ff::geometry::Region kDriven = ff::geometry::Region::half_space(Eigen::Vector3d(-1, 0, 0), -4.9);
constexpr int kLoadSteps = 4;

ff::geometry::RigidMotion twist_motion() {
  ff::geometry::RigidMotion r;
  r.axis = Eigen::Vector3d::UnitX();
  r.center = Eigen::Vector3d(0, 0.5, 0.5);
  r.angle = M_PI / 2;
  return r;
}

ff::material::Material beam_material() { return {5e6, 0.45, 1000}; }

ff::Points probes() { return ff::scene::read_probe_file(std::string(FREEFORM_SOURCE_DIR) + "/data/beam/probes_41x9x9.txt"); }

ff::modes::ModeSet build_beam(bool twist, int m) {
  ff::modes::BuildSettings s;
  s.input = "box:5x1x1";
  s.modes = m;
  s.material = beam_material();
  s.held_regions = {kHeld};
  if (twist) s.driven_regions = {kDriven};
  return ff::modes::build_modes(s);
}

// one build per load and m, reused (m = 16 runs the first 16 modes of the m = 32 build)
const ff::modes::ModeSet& modes(bool twist, int build_m) {
  static std::map<std::pair<bool, int>, ff::modes::ModeSet> built;
  const auto key = std::make_pair(twist, build_m);
  auto it = built.find(key);
  if (it == built.end()) it = built.emplace(key, build_beam(twist, build_m)).first;
  return it->second;
}

const ff::Points& fem_solution(bool twist, double h = 0.25) {
  static std::map<std::pair<bool, double>, ff::Points> cache;
  ff::Points& out = cache[{twist, h}];
  if (out.rows() > 0) return out;
  const auto xs = ff::fem::planes_with(0, 5, h, {0.1, 4.9}), ys = ff::fem::planes_with(0, 1, h, {});
  ff::fem::FemOptions opt;
  opt.gravity = twist ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0, -9.81, 0);
  ff::fem::FemSolver fem(ff::fem::elevate_to_quadratic(ff::fem::structured_box_mesh(xs, ys, ys)), beam_material(), {}, opt);
  fem.add_held(kHeld);
  if (twist) fem.add_driven(kDriven, twist_motion());
  for (int s = 1; s <= kLoadSteps; ++s) EXPECT_TRUE(fem.solve_static(double(s) / kLoadSteps).converged);
  out = fem.positions(probes());
  return out;
}

/// The reduced answer's error at the probes, against the FEM; with `estimated`, also its
/// a-posteriori estimate (sim/error_estimate.hpp, the default enlarged space of 4m modes).
double reduced_error(bool twist, long m, int build_m = 32, double* estimated = nullptr, double fem_h = 0.25) {
  ff::sim::SimulatorOptions opt;
  opt.is_static = true;
  opt.use_modes = m;
  opt.gravity = twist ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0, -9.81, 0);
  ff::sim::Simulator sim(modes(twist, build_m), opt);
  EXPECT_TRUE(sim.add_held(kHeld));
  if (twist) EXPECT_TRUE(sim.add_driven(kDriven, twist_motion()).second);
  for (int s = 1; s <= kLoadSteps; ++s) EXPECT_TRUE(sim.solve_static(double(s) / kLoadSteps).converged);
  const ff::Points x = sim.skin(probes()).positions(sim.state());
  const double err = ff::sim::compare_positions(x, fem_solution(twist, fem_h), 5.0).normalized_mse;
  std::printf("%s m = %ld: normalized MSE %.3e against the FEM at h = %.3g m\n", twist ? "twist" : "bend", m, err, fem_h);
  if (estimated) {
    ff::sim::StaticErrorEstimator est = ff::sim::make_error_estimator(modes(twist, build_m), m, opt);
    EXPECT_TRUE(est.enlarged().add_held(kHeld));
    if (twist) EXPECT_TRUE(est.enlarged().add_driven(kDriven, twist_motion()).second);
    *estimated = est.estimate(sim, 1.0, probes()).probes.normalized_mse;
    std::printf("  estimated %.3e (effectivity %.2f)\n", *estimated, *estimated / err);
  }
  return err;
}
}  // namespace

// measured figures (see the file comment); the tests allow 1.3 times these
constexpr double BEND16 = 1.32e-5, BEND32 = 1.36e-5, TWIST16 = 2.18e-7, TWIST32 = 5.41e-8, BEND40 = 9.45e-7;
TEST(BeamAccuracy, BendM16) { EXPECT_LT(reduced_error(false, 16), 1.3 * BEND16); }
TEST(BeamAccuracy, BendM32) { EXPECT_LT(reduced_error(false, 32), 1.3 * BEND32); }
TEST(BeamAccuracy, TwistM16) { EXPECT_LT(reduced_error(true, 16), 1.3 * TWIST16); }
TEST(BeamAccuracy, TwistM32) { EXPECT_LT(reduced_error(true, 32), 1.3 * TWIST32); }
// m = 40 takes the pressure degree 3 (default_pressure_degree, docs/locking.md): with the
// earlier rule (degree 2 up to m = 63) the bend at m = 40 was 2x worse than at m = 32, not better
// the a-posteriori estimate within a factor two of the error against the FEM (docs/accuracy.md,
// "Error estimates", has the table at every m against the h = 1/10 reference). The FEM here is
// at h = 1/6: the one at 1/4 is 2.4e-6 from its limit (docs/fem.md), a fifth of the bend's
// error at m = 16, and put the bend's effectivity at 2.14 where h = 1/10 gives 1.49
TEST(BeamAccuracy, ErrorEstimateWithinAFactorTwoAtM16) {
  for (bool twist : {false, true}) {
    double estimated = 0;
    const double err = reduced_error(twist, 16, 32, &estimated, 1.0 / 6);
    EXPECT_GT(estimated, 0.5 * err) << (twist ? "twist" : "bend");
    EXPECT_LT(estimated, 2.0 * err) << (twist ? "twist" : "bend");
  }
}
TEST(BeamAccuracy, BendM40) { EXPECT_LT(reduced_error(false, 40, 40), 1.3 * BEND40); }
