// Numerical stability on the hard cases of EVALUATION.md (docs/robustness.md): each
// case builds modes and solves, and checks that nothing is NaN or Inf, the eigenpairs are
// accurate and M-orthonormal, Newton converges within its budget (or says why not), static
// load steps decrease the energy monotonically, and, where one exists, an independent answer
// (Euler-Bernoulli beam theory, exact scaling laws, the prescribed motion).
#include "test_support.hpp"

#include <cmath>
#include <fstream>
#include <functional>

#include "freeform/fem/fem_solver.hpp"
#include "freeform/fem/tet_mesh.hpp"
#include "freeform/sim/simulator.hpp"

using namespace freeform;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Outcome {
  modes::ModeSet modes;
  std::vector<sim::StepReport> steps;
  Points probe;  ///< deformed probe positions at the end
};

modes::BuildSettings box_settings(const Eigen::Vector3d& size, int m, double E, double nu) {
  modes::BuildSettings b;
  char input[128];
  std::snprintf(input, sizeof input, "box:%.17gx%.17gx%.17g", size.x(), size.y(), size.z());
  b.input = input;
  b.modes = m;
  b.material.youngs = E;
  b.material.poisson = nu;
  b.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.02 * size.x())};
  // a square cross-section has equal pairs of eigenvalues: cutting one leaves an arbitrary mix
  // (run to run and scale to scale), so each case keeps whole clusters
  b.complete_clusters = true;
  return b;
}

/// Builds and runs `load_steps` static steps (or `steps` of dynamics when dt > 0).
Outcome run(const modes::BuildSettings& b, const Points& probe, int load_steps, double dt = 0,
            const std::function<void(sim::Simulator&)>& setup = {}) {
  Outcome o;
  o.modes = modes::build_modes(b);
  sim::SimulatorOptions opt;
  opt.is_static = dt == 0;
  if (dt > 0) opt.time_step = dt;
  opt.gravity = Eigen::Vector3d(0, -9.81, 0);
  sim::Simulator s(o.modes, opt);
  for (const auto& r : b.held_regions) s.add_held(r);
  if (setup) setup(s);
  for (int k = 1; k <= load_steps; ++k) o.steps.push_back(dt == 0 ? s.solve_static(double(k) / load_steps) : s.step());
  o.probe = s.skin(probe).positions(s.state());
  return o;
}

/// The checks every case must pass.
void expect_healthy(const Outcome& o, const std::string& name) {
  SCOPED_TRACE(name);
  EXPECT_TRUE(o.modes.weights.allFinite() && o.modes.eigen.eigenvalues.allFinite());
  EXPECT_LT(o.modes.eigen.residuals.maxCoeff(), 1e-8);
  EXPECT_LT(o.modes.eigen.orthonormality_error, 1e-8);
  EXPECT_EQ(o.modes.spurious_modes, 0);
  EXPECT_TRUE(o.probe.allFinite());
  for (size_t k = 0; k < o.steps.size(); ++k) {
    const auto& r = o.steps[k];
    EXPECT_TRUE(r.converged) << "step " << k << ": " << r.message;
    EXPECT_TRUE(std::isfinite(r.energy) && std::isfinite(r.elastic_energy));
    for (size_t i = 1; i < r.energy_history.size(); ++i)
      EXPECT_LE(r.energy_history[i], r.energy_history[i - 1] + 1e-12 * std::abs(r.energy_history[i - 1]))
          << "step " << k << " iteration " << i;
  }
}

Points tip(const Eigen::Vector3d& size) {
  Points p(1, 3);
  p << size.x(), 0.5 * size.y(), 0.5 * size.z();
  return p;
}

}  // namespace

TEST(HardCases, NearlyIncompressible) {
  // nu = 0.49 and 0.499: the locking-free volumetric term keeps the bend close to nu = 0.45's
  // (a locked model would stiffen by orders of magnitude as lambda grows 10x and 100x)
  const Eigen::Vector3d size(5, 1, 1);
  double deflection[3];
  int i = 0;
  for (double nu : {0.45, 0.49, 0.499}) {
    const Outcome o = run(box_settings(size, 8, 5e6, nu), tip(size), 3);
    expect_healthy(o, "nu " + std::to_string(nu));
    deflection[i++] = 0.5 - o.probe(0, 1);
  }
  EXPECT_GT(deflection[1], 0.85 * deflection[0]);
  EXPECT_GT(deflection[2], 0.80 * deflection[0]);
}

TEST(HardCases, ThinRodMatchesBeamTheory) {
  // aspect 1:100 cantilever under its weight: Euler-Bernoulli w = q L^4 / (8 E I),
  // q = rho g a^2, I = a^4 / 12 (shear is 1e-4 of bending at this aspect); nu = 0
  const double L = 10, a = 0.1, E = 1.5e11, rho = 1000, g = 9.81;
  const Eigen::Vector3d size(L, a, a);
  modes::BuildSettings b = box_settings(size, 12, E, 0.0);
  b.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.05)};
  const Outcome o = run(b, tip(size), 2);
  expect_healthy(o, "rod");
  const double Lfree = L - 0.05;
  const double w_theory = rho * g * a * a * std::pow(Lfree, 4) / (8 * E * std::pow(a, 4) / 12);
  const double w = 0.5 * a - o.probe(0, 1);
  EXPECT_NEAR(w / w_theory, 1.0, 0.05) << "reduced " << w << " m, beam theory " << w_theory << " m";
}

TEST(HardCases, RandomKernelPlacementsKeepTheRodOnBeamTheory) {
  // the rod above with every kernel node moved randomly by up to 25% and 50% of h_k per axis:
  // the moment matrices stay invertible, the modes healthy, and the deflection on beam theory
  const double L = 10, a = 0.1, E = 1.5e11, rho = 1000, g = 9.81;
  const Eigen::Vector3d size(L, a, a);
  const double w_theory = rho * g * a * a * std::pow(L - 0.05, 4) / (8 * E * std::pow(a, 4) / 12);
  for (double jitter : {0.25, 0.5})
    for (int seed : {1, 2}) {
      modes::BuildSettings b = box_settings(size, 12, E, 0.0);
      b.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.05)};
      b.kernel_jitter = jitter;
      b.kernel_seed = seed;
      const Outcome o = run(b, tip(size), 2);
      const std::string name = "jitter " + std::to_string(jitter) + " seed " + std::to_string(seed);
      expect_healthy(o, name);
      EXPECT_LT(o.modes.moment.max_condition, b.max_moment_condition) << name;
      const double w = 0.5 * a - o.probe(0, 1);
      std::printf("%s: deflection / beam theory %.4f, worst moment condition %.3g\n", name.c_str(), w / w_theory, o.modes.moment.max_condition);
      EXPECT_NEAR(w / w_theory, 1.0, 0.05) << name << ": reduced " << w << " m, beam theory " << w_theory << " m";
    }
}

TEST(HardCases, SparsePointCloudWithAHoleSagsLikeTheDenseCloud) {
  // a ball of radius 0.5 m given only as points on its surface: 6000 (dense) and 300 with a
  // polar cap of 30 degrees cut away (sparse, with a hole). The alpha wrap must close both into
  // the ball; held at the bottom, each sags under its weight, and the sparse one like the dense
  const double R = 0.5;
  auto cloud = [&](int n, double hole_deg) {
    std::string text;
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
      const double y = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - y * y);
      if (std::acos(y) < hole_deg * kPi / 180.0) continue;  // the cap around +y is missing
      char line[96];
      std::snprintf(line, sizeof line, "%.9f %.9f %.9f\n", R * r * std::cos(golden * i), R * y, R * r * std::sin(golden * i));
      text += line;
    }
    return text;
  };
  fft::TempDir dir;
  double sag[2], volume[2];
  const char* names[2] = {"dense.xyz", "sparse_holed.xyz"};
  for (int c = 0; c < 2; ++c) {
    std::ofstream(dir.file(names[c])) << (c == 0 ? cloud(6000, 0) : cloud(300, 30));
    modes::BuildSettings b;
    b.input = dir.file(names[c]);
    b.modes = 6;
    b.material.youngs = 1e5;
    b.material.poisson = 0.3;
    b.held_regions = {geometry::Region::half_space({0, 1, 0}, -0.4)};  // y <= -0.4
    b.complete_clusters = true;
    Points top(1, 3);
    top << 0, 0.6 * R, 0;  // inside both: the wrap closes the hole flat, about 0.87 R up
    const Outcome o = run(b, top, 2);
    expect_healthy(o, names[c]);
    EXPECT_EQ(o.modes.volume_method, "alpha_wrap");
    volume[c] = o.modes.enclosed_volume;
    sag[c] = 0.6 * R - o.probe(0, 1);
    std::printf("%s: volume %.4f m^3 (ball %.4f), top sag %.4e m\n", names[c], volume[c], 4.0 / 3.0 * kPi * R * R * R, sag[c]);
  }
  const double ball = 4.0 / 3.0 * kPi * R * R * R;
  EXPECT_NEAR(volume[0] / ball, 1.0, 0.05);
  EXPECT_NEAR(volume[1] / ball, 1.0, 0.15);
  EXPECT_GT(sag[0], 0);
  EXPECT_NEAR(sag[1] / sag[0], 1.0, 0.15);
}

TEST(HardCases, ThinPlateMatchesPlateStripTheory) {
  // a 10 x 10 x 0.1 cantilever plate (aspect 1:100) under its weight, nu = 0: the same
  // Euler-Bernoulli deflection per unit width
  const double L = 10, t = 0.1, E = 1.5e11, rho = 1000, g = 9.81;
  const Eigen::Vector3d size(L, t, L);
  modes::BuildSettings b = box_settings(size, 12, E, 0.0);
  b.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.05)};
  Points probe(1, 3);
  probe << L, 0.5 * t, 0.5 * L;
  const Outcome o = run(b, probe, 2);
  expect_healthy(o, "plate");
  const double Lfree = L - 0.05;
  const double w_theory = rho * g * t * std::pow(Lfree, 4) / (8 * E * std::pow(t, 3) / 12);
  const double w = 0.5 * t - o.probe(0, 1);
  EXPECT_NEAR(w / w_theory, 1.0, 0.05) << "reduced " << w << " m, theory " << w_theory << " m";
}

TEST(HardCases, StiffnessContrastAgreesWithTheFemReference) {
  // the beam with its free half (x >= 2.5) 1e4 and 1e6 times stiffer than the held half. The
  // stiff half turns almost rigidly about the soft one; a full Newton step along the tangent of
  // that turn stretches it, and before the watchdog step (simulator.cpp) Newton crept through
  // dozens of short steps (65 iterations at 1e4, no convergence at 1e6; FEM: 140 to 280).
  // Independent answer: the quadratic-tet FEM on a mesh with planes at the held slab and at the
  // material interface; at both contrasts the stiff half is rigid in effect, so the FEM tips agree
  const Eigen::Vector3d size(5, 1, 1);
  double fem_tip[2], reduced_tip[2];
  int c = 0;
  for (double contrast : {1e4, 1e6}) {
    const std::string name = "contrast " + std::to_string(contrast);
    material::MaterialOverride stiff;
    stiff.region = geometry::Region::half_space({-1, 0, 0}, -2.5);  // x >= 2.5
    stiff.youngs = 5e6 * contrast;
    modes::BuildSettings b = box_settings(size, 8, 5e6, 0.45);
    b.material_overrides = {stiff};
    const Outcome o = run(b, tip(size), 3);
    expect_healthy(o, name);
    reduced_tip[c] = o.probe(0, 1) - 0.5;

    fem::FemOptions fo;
    fo.gravity = Eigen::Vector3d(0, -9.81, 0);
    const auto xs = fem::planes_with(0, 5, 0.5, {0.1, 2.5});
    const auto ys = fem::planes_with(0, 1, 0.5, {});
    fem::FemSolver f(fem::elevate_to_quadratic(fem::structured_box_mesh(xs, ys, ys)), b.material, {stiff}, fo);
    f.add_held(b.held_regions[0]);
    for (int k = 1; k <= 3; ++k) {
      const auto rep = f.solve_static(k / 3.0);
      EXPECT_TRUE(rep.converged) << name << " FEM load step " << k << ": " << rep.message;
    }
    fem_tip[c] = (f.positions(tip(size)) - tip(size))(0, 1);
    std::printf("%s: reduced tip %.5f m, FEM (h = 0.5) %.5f m; Newton iterations per load step", name.c_str(),
                reduced_tip[c], fem_tip[c]);
    for (const auto& st : o.steps) std::printf(" %d (watchdog %d of %d kept)", st.iterations, st.watchdog_accepted, st.watchdog_steps);
    std::printf("\n");
    EXPECT_NEAR(reduced_tip[c] / fem_tip[c], 1.0, 0.12) << name;
    ++c;
  }
  EXPECT_NEAR(fem_tip[1] / fem_tip[0], 1.0, 1e-3);
}
