// Ground contact (sim/terms/ground_contact_term.hpp) against analytic answers: a resting body
// carries its weight, a block on an incline sticks or slides as Coulomb says, nothing crosses
// the plane, a scene in millimetres is the scene in metres; and the term's derivatives against
// finite differences.
#include "test_support.hpp"
#include "contact_support.hpp"

#include <cmath>
#include <fstream>
#include <random>

#include <Eigen/Eigenvalues>

#include "freeform/io/mode_file.hpp"
#include "freeform/io/surface_output.hpp"
#include "freeform/scene/scene.hpp"
#include "freeform/sim/simulator.hpp"
#include "freeform/sim/terms/contact_barrier.hpp"
#include "freeform/sim/terms/ground_contact_term.hpp"

using namespace freeform;
using sim::HandleMatrix;

namespace {

constexpr double kPi = 3.14159265358979323846;

using fft::stiff_cube;
using fft::surface_samples;

Points centre(double a) {
  Points p(1, 3);
  p << a / 2, a / 2, a / 2;
  return p;
}

}  // namespace

TEST(GroundContact, BarrierAndFrictionMatchFiniteDifferences) {
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.use_modes = 6;
  sim::Simulator S(ms, o);
  const auto sk = S.skin(surface_samples(0.5));
  const long N4 = 4 * S.handles();
  sim::GroundContact c;
  c.offset = -2e-4;
  c.stiffness = 1e6;
  c.distance = 5e-4;
  c.friction = 0.4;
  c.slip_velocity = 5e-4;  // eps = 5e-6 m at h = 0.01: slips of 1e-5 m fall on both sides of it
  HandleMatrix Z0 = HandleMatrix::Zero(3, N4);
  sim::GroundContactTerm term(c, sk, Z0);
  // the step starts with the bottom in the barrier's band; then a state that slides (some samples
  // beyond the smoothing, some within) and presses further down, still above the plane
  term.begin_step(Z0, 0.01);
  std::mt19937 gen(5);
  std::normal_distribution<double> n(0, 1);
  HandleMatrix Z = HandleMatrix::Zero(3, N4);
  for (long k = 0; k < N4; ++k) Z(0, k) = 2e-5 * n(gen);
  Z(1, 3) = -5e-5;  // pressed toward the plane
  HandleMatrix G = HandleMatrix::Zero(3, N4);
  MatrixX H = MatrixX::Zero(3 * N4, 3 * N4);
  const double E = term.evaluate(Z, &G, &H);
  ASSERT_TRUE(std::isfinite(E));
  ASSERT_GT(G.norm(), 0);
  const double h = 1e-9;
  double worst_g = 0, worst_h = 0;
  for (long k = 0; k < 3 * N4; ++k) {
    HandleMatrix Zp = Z, Zm = Z;
    Zp(k / N4, k % N4) += h;
    Zm(k / N4, k % N4) -= h;
    HandleMatrix Gp = HandleMatrix::Zero(3, N4), Gm = HandleMatrix::Zero(3, N4);
    const double Ep = term.evaluate(Zp, &Gp, nullptr), Em = term.evaluate(Zm, &Gm, nullptr);
    worst_g = std::max(worst_g, std::abs((Ep - Em) / (2 * h) - G(k / N4, k % N4)));
    const HandleMatrix dG = (Gp - Gm) / (2 * h);
    for (long j = 0; j < 3 * N4; ++j) worst_h = std::max(worst_h, std::abs(dG(j / N4, j % N4) - H(j, k)));
  }
  EXPECT_LT(worst_g, 1e-5 * G.norm());
  EXPECT_LT(worst_h, 1e-4 * H.norm());
  // the Hessian is positive semi-definite (each sample's coefficient is)
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<MatrixX>(H).eigenvalues().minCoeff(), -1e-9 * H.norm());
  // a state through the plane is infinite; max_step stops a step toward it at 90% of the gap.
  // The first mode's weight is constant: its translation moves every sample alike
  const double w0 = sk.a(3, 0);
  ASSERT_LT((sk.a.row(3).array() - w0).abs().maxCoeff(), 1e-9 * std::abs(w0));
  HandleMatrix D = HandleMatrix::Zero(3, N4);
  D(1, 3) = -1.0 / w0;  // every sample down by 1 m
  const double alpha = term.max_step(Z0, D);
  EXPECT_NEAR(alpha, 0.9 * 2e-4, 1e-12);
  EXPECT_TRUE(std::isinf(term.evaluate(Z0 + 1.2 * alpha / 0.9 * D, nullptr, nullptr)));
}

TEST(GroundContact, ARestingBodyCarriesItsWeightAndStaysPut) {
  // the cube on the ground for 10 s (implicit Euler, 1/60 s): the ground's force is its weight
  // within 1% and it drifts less than 1e-4 of its size once settled
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.gravity = {0, -9.81, 0};
  sim::Simulator S(ms, o);
  sim::GroundContact c;
  c.offset = -0.5e-3 * ms.bounding_length;  // starting within the barrier's band
  S.set_ground(c, surface_samples(0.5));
  const auto probe = S.skin(centre(0.5));
  const double weight = 500 * 0.125 * 9.81;
  Eigen::Vector3d settled = Eigen::Vector3d::Zero();
  for (int k = 1; k <= 600; ++k) {
    const auto r = S.step();
    ASSERT_TRUE(r.converged) << k << ": " << r.message;
    ASSERT_GT(S.ground_gap(), 0) << k;
    if (k == 60) settled = probe.positions(S.state()).row(0).transpose();
  }
  const Eigen::Vector3d f = S.ground_force();
  EXPECT_NEAR(f.y() / weight, 1.0, 0.01) << "ground force " << f.transpose() << " N, weight " << weight << " N";
  EXPECT_LT(std::hypot(f.x(), f.z()), 1e-3 * weight);
  const Eigen::Vector3d end = probe.positions(S.state()).row(0).transpose();
  EXPECT_LT((end - settled).norm(), 1e-4 * 0.5) << "drift " << (end - settled).transpose();
}

namespace {
/// The cube under `gravity` on the ground y >= 0 with friction mu, starting within the barrier's band.
sim::Simulator cube_on_ground(const Eigen::Vector3d& gravity, double mu) {
  sim::SimulatorOptions o;
  o.gravity = gravity;
  sim::Simulator S(stiff_cube(), o);
  sim::GroundContact c;
  c.offset = -0.5e-3 * stiff_cube().bounding_length;
  c.friction = mu;
  S.set_ground(c, surface_samples(0.5));
  return S;
}

/// The cube on a ground tilted by theta (gravity tilted instead), friction mu: the centre's
/// positions along the slope, one per step of 1/60 s, for `steps` steps.
std::vector<double> slide(double theta, double mu, int steps) {
  sim::Simulator S = cube_on_ground(9.81 * Eigen::Vector3d(std::sin(theta), -std::cos(theta), 0), mu);
  const auto probe = S.skin(centre(0.5));
  std::vector<double> x;
  for (int k = 0; k < steps; ++k) {
    const auto r = S.step();
    EXPECT_TRUE(r.converged) << k << ": " << r.message;
    EXPECT_GT(S.ground_gap(), 0) << k;
    x.push_back(probe.positions(S.state())(0, 0));
  }
  return x;
}
}  // namespace

TEST(GroundContact, ABlockOnAnInclineSticksWhenFrictionHoldsIt) {
  // mu = 0.5 > tan(20 deg) = 0.364: over 2 s once settled it moves less than 1e-4 of its size
  const auto x = slide(20 * kPi / 180, 0.5, 150);
  EXPECT_LT(std::abs(x.back() - x[29]), 1e-4 * 0.5) << "moved " << x.back() - x[29] << " m";
}

TEST(GroundContact, ABlockOnAnInclineSlidesWithCoulombsAcceleration) {
  // mu = 0.2 < tan(20 deg): a = g (sin - mu cos) within 2%, from a quadratic fit over 1 s
  const double theta = 20 * kPi / 180, mu = 0.2, h = 1.0 / 60;
  const auto x = slide(theta, mu, 90);
  // least squares x = c0 + c1 t + c2 t^2 over steps 30..89
  const double a = fft::fitted_acceleration(x, 30, 90, h);
  const double expected = 9.81 * (std::sin(theta) - mu * std::cos(theta));
  EXPECT_NEAR(a / expected, 1.0, 0.02) << "acceleration " << a << " m/s^2, Coulomb " << expected;
}

// The friction Hessian's upper bound (contact::slip_potential, taken by Newton after a
// backtracked step in contact): its quadratic at u lies above f0(|v|) for every v, sliding or
// within the smoothing; IPC's exact Hessian's quadratic does not (it dips below f0 across the
// kink at zero slip), which is why a step from a sliding contact overshoots a sticking answer.
TEST(GroundContact, FrictionsUpperBoundLiesAboveItsPotentialAndTheExactQuadraticDoesNot) {
  const double eps = 1e-3;
  std::mt19937 gen(11);
  std::normal_distribution<double> n(0, 1);
  const auto quadratic = [](const sim::contact::SlipPotential& f, const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return f.value + f.gradient.dot(v - u) + 0.5 * (v - u).dot(f.hessian * (v - u));
  };
  const auto f0 = [eps](const Eigen::Vector2d& v) { return sim::contact::slip_potential(v, eps).value; };
  double worst_bound = 0, worst_exact = 0;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector2d u = eps * std::exp(2 * n(gen)) * Eigen::Vector2d(n(gen), n(gen)).normalized();
    const Eigen::Vector2d v = eps * std::exp(2 * n(gen)) * Eigen::Vector2d(n(gen), n(gen)).normalized();
    const auto bound = sim::contact::slip_potential(u, eps, true), exact = sim::contact::slip_potential(u, eps);
    EXPECT_EQ(bound.value, exact.value);
    EXPECT_EQ(bound.gradient, exact.gradient);
    const double scale = std::max({f0(u), f0(v), eps});
    worst_bound = std::min(worst_bound, (quadratic(bound, u, v) - f0(v)) / scale);
    worst_exact = std::min(worst_exact, (quadratic(exact, u, v) - f0(v)) / scale);
    // the bound's curvature is the exact one's plus a positive semi-definite part
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(bound.hessian - exact.hessian).eigenvalues().minCoeff(),
              -1e-12 * bound.hessian.norm());
  }
  EXPECT_GT(worst_bound, -1e-12);
  EXPECT_LT(worst_exact, -0.5);  // measured -2: the exact quadratic is far below across the kink
}

// A cube thrown along the ground stops where Coulomb says: implicit Euler with the friction
// force mu m g decelerates it by a = mu g a step, v_k = v0 - k a h while positive, so it slides
// h sum_k v_k and then sticks. This is the stop a sliding contact's Newton step overshot.
TEST(GroundContact, AThrownBlockStopsWhereCoulombSaysAndStaysThere) {
  const double mu = 0.3, v0 = 1.5, a = mu * 9.81;
  sim::Simulator S = cube_on_ground({0, -9.81, 0}, mu);
  const double h = S.options().time_step;
  const auto probe = S.skin(centre(0.5));
  for (int k = 0; k < 60; ++k) ASSERT_TRUE(S.step().converged);  // settled: the lagged normal force is the weight
  // thrown along x: the first mode is constant, so its translation column moves every point alike
  const double w0 = S.skin(centre(0.5)).a(3, 0);
  HandleMatrix V = HandleMatrix::Zero(3, S.state().cols());
  V(0, 3) = v0 / w0;
  S.set_state(S.state(), V);
  const double x0 = probe.positions(S.state())(0, 0);
  double expected = 0;
  for (int k = 1; v0 - k * a * h > 0; ++k) expected += h * (v0 - k * a * h);
  int iterations = 0;
  std::vector<double> x;
  for (int k = 0; k < 120; ++k) {
    const auto r = S.step();
    ASSERT_TRUE(r.converged) << k << ": " << r.message;
    iterations += r.iterations;
    x.push_back(probe.positions(S.state())(0, 0) - x0);
  }
  // measured 0.99987 of it, and 3e-8 m of creep in the second second
  EXPECT_NEAR(x[59] / expected, 1.0, 0.01) << "slid " << x[59] << " m, Coulomb " << expected << " m";
  EXPECT_LT(std::abs(x.back() - x[59]), 1e-4 * 0.5) << "moved " << x.back() - x[59] << " m after stopping";
  RecordProperty("newton_iterations", iterations);
}

TEST(GroundContact, AFastBodyNeverCrossesTheGround) {
  // thrown down at 10 m/s from 5 cm: the first step would carry it 12 cm below the plane
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.gravity = {0, -9.81, 0};
  o.initial_velocity = {0, -10, 0};
  sim::Simulator S(ms, o);
  sim::GroundContact c;
  c.offset = -0.05;
  S.set_ground(c, surface_samples(0.5));
  for (int k = 0; k < 30; ++k) {
    const auto r = S.step();
    ASSERT_TRUE(r.converged) << k << ": " << r.message;
    ASSERT_GT(S.ground_gap(), 0) << k;
  }
  EXPECT_LT(S.ground_gap(), 1e-3 * ms.bounding_length);  // it came down onto the ground
}

TEST(GroundContact, AnObjectStartingBelowTheGroundIsRefusedWithWhere) {
  sim::SimulatorOptions o;
  sim::Simulator S(stiff_cube(), o);
  try {
    S.set_ground({0, 1, 0}, 0.01, surface_samples(0.5));
    FAIL() << "accepted an object starting below the ground";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("below the plane"), std::string::npos) << e.what();
  }
}

TEST(GroundContact, MillimetresGiveTheAnswerInMetres) {
  // the drop in mm, kg and s (E in kg/(mm s^2): 1 Pa = 1e-3 of it; rho in kg/mm^3) is the drop in
  // metres scaled by 1e3, to 1e-7 of its size (measured: 2e-8; with the default tolerance, 1e-6 L
  // per step, the two runs differ by 9e-7 of the size)
  auto run = [](double unit) {
    const modes::ModeSet ms = fft::contact_cube(0.5 * unit, 1e8 / unit, 500 / (unit * unit * unit));
    sim::SimulatorOptions o;
    o.gravity = {0, -9.81 * unit, 0};
    o.solver.tolerance = 1e-11;  // tight, so that the comparison sees the scaling and not the tolerance
    sim::Simulator S(ms, o);
    sim::GroundContact c;
    c.offset = -0.002 * unit;
    c.friction = 0.3;
    S.set_ground(c, surface_samples(0.5 * unit));
    Points corner(1, 3);
    corner << 0.5 * unit, 0, 0.5 * unit;
    const auto probe = S.skin(corner);
    for (int k = 0; k < 20; ++k) EXPECT_TRUE(S.step().converged);
    return Eigen::Vector3d(probe.positions(S.state()).row(0).transpose() / unit);
  };
  const Eigen::Vector3d metres = run(1), millimetres = run(1e3);
  EXPECT_LT((metres - millimetres).norm(), 1e-7 * 0.5) << metres.transpose() << " against " << millimetres.transpose();
}

TEST(GroundContact, SceneSettingsAreReadAndAnObjectStartingBelowIsNamed) {
  fft::TempDir dir;
  io::write_mode_file(stiff_cube(), dir.file("cube.h5"));
  auto scene_with = [&](double offset) {
    std::ofstream(dir.file("scene.json")) << R"({"frames": 3, "objects": [{"modes": "cube.h5"}],
      "ground": {"normal": [0, 1, 0], "offset": )" << offset << R"(, "friction": 0.3, "distance": 0.001},
      "output": {"mesh_format": "none", "vtu": false}})";
    return scene::read_scene(dir.file("scene.json"));
  };
  const auto scene = scene_with(-0.0005);
  ASSERT_TRUE(scene.ground.has_value());
  EXPECT_EQ(scene.ground->friction, 0.3);
  EXPECT_EQ(scene.ground->distance, 0.001);
  EXPECT_EQ(scene::run_scene(scene, dir.file("out")).not_converged, 0);
  try {
    scene::run_scene(scene_with(0.01), dir.file("out2"));
    FAIL() << "ran an object that starts below the ground";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("objects[0]"), std::string::npos) << what;
    EXPECT_NE(what.find("below the plane"), std::string::npos) << what;
  }
}
