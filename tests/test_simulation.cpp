#include "test_support.hpp"
#include "objective_fd.hpp"

#include <csignal>
#include <fstream>
#include <sys/wait.h>
#include <thread>

#include "freeform/io/surface_output.hpp"
#include "freeform/io/trajectory_file.hpp"
#include "freeform/scene/scene.hpp"
#include "freeform/sim/simulator.hpp"

using namespace freeform;

namespace {
modes::ModeSet small_beam(bool held, int m = 8, std::vector<geometry::Region> driven = {}) {
  modes::BuildSettings s;
  s.input = "box:2x0.5x0.5";
  s.modes = m;
  s.kernel_spacing = 0.125;
  s.material = {1e5, 0.3, 1000};
  if (held) s.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.05)};
  s.driven_regions = std::move(driven);
  return modes::build_modes(s);
}

const modes::ModeSet& free_modes() { static const auto m = small_beam(false); return m; }
const modes::ModeSet& held_modes() { static const auto m = small_beam(true); return m; }
}  // namespace

TEST(NeoHookean, RestIsStressFreeAndDerivativesMatchFiniteDifferences) {
  sim::NeoHookean nh{2e5, 5e4};
  EXPECT_NEAR(nh.energy(sim::Mat3::Identity()), 0.0, 1e-9);
  EXPECT_LT(nh.stress(sim::Mat3::Identity()).norm(), 1e-9);
  std::mt19937 gen(3);
  std::normal_distribution<double> n(0, 0.3);
  for (int trial = 0; trial < 5; ++trial) {
    sim::Mat3 F;
    for (int i = 0; i < 9; ++i) F.data()[i] = (i % 4 == 0 ? 1.0 : 0.0) + n(gen);
    if (trial == 4) F.col(0) *= -1;  // inverted
    const sim::Mat3 P = nh.stress(F);
    const sim::Mat9 H = nh.hessian(F);
    ASSERT_TRUE(std::isfinite(nh.energy(F)));
    const double eps = 1e-6;
    double worst_p = 0, worst_h = 0;
    for (int i = 0; i < 9; ++i) {
      sim::Mat3 Fp = F, Fm = F;
      Fp.data()[i] += eps;  // column-major: index r + 3 s
      Fm.data()[i] -= eps;
      worst_p = std::max(worst_p, std::abs((nh.energy(Fp) - nh.energy(Fm)) / (2 * eps) - P.data()[i]));
      const sim::Mat3 dP = (nh.stress(Fp) - nh.stress(Fm)) / (2 * eps);
      for (int j = 0; j < 9; ++j) worst_h = std::max(worst_h, std::abs(dP.data()[j] - H(j, i)));
    }
    ASSERT_GT(P.norm(), 1e3);
    EXPECT_LT(worst_p, 1e-6 * P.norm()) << trial;
    EXPECT_LT(worst_h, 1e-6 * H.norm()) << trial;
    Eigen::SelfAdjointEigenSolver<sim::Mat9> eig(nh.projected_hessian(F));
    EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-8 * H.norm());
    // rotation invariance
    const sim::Mat3 R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    EXPECT_NEAR(nh.energy(R * F), nh.energy(F), 1e-9 * std::max(1.0, std::abs(nh.energy(F))));
  }
}

// Near rest the energy is O(mu |H|^2) while the textbook form adds O(mu) terms that cancel;
// the density must keep its accuracy relative to the strain energy, not to the modulus
// (the 1:100 thin plate of test_hard_cases.cpp failed its line search on that rounding).
// References: the textbook form in long double, and linear elasticity at tiny strains.
TEST(NeoHookean, SmallStrainsKeepTheirAccuracyRelativeToTheStrainEnergy) {
  const double E = 1.5e11, nu = 0.3;
  const sim::NeoHookean nh{E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))};
  using Mat3L = Eigen::Matrix<long double, 3, 3>;
  std::mt19937 gen(11);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 5; ++trial) {
    sim::Mat3 H0;
    for (int i = 0; i < 9; ++i) H0.data()[i] = n(gen);
    // textbook Psi and P at F = I + H in long double (rounding ~1e-19 mu: 3e-13 of Psi at |H| = 1e-3)
    const sim::Mat3 H = 1e-3 * H0;
    const Mat3L F = Mat3L::Identity() + H.cast<long double>();
    const long double lb = nh.lambda_bar(), g = nh.gamma(), mu = nh.mu;
    const long double J = F.determinant();
    Mat3L cof;
    cof.col(0) = F.col(1).cross(F.col(2));
    cof.col(1) = F.col(2).cross(F.col(0));
    cof.col(2) = F.col(0).cross(F.col(1));
    const long double psi_ref = 0.5L * (lb * (J - g) * (J - g) + mu * F.squaredNorm() - lb * (1 - g) * (1 - g) - 3 * mu);
    const Mat3L P_ref = mu * F + lb * (J - g) * cof;
    const double psi = nh.energy_of_displacement(H);
    const sim::Mat3 P = nh.stress_of_displacement(H);
    // double's rounding of the textbook form is ~1e-16 mu, 1e-12 to 1e-11 of Psi here
    EXPECT_LT(std::abs(psi - double(psi_ref)), 1e-12 * std::abs(double(psi_ref))) << trial << ": " << (psi - double(psi_ref)) / double(psi_ref);
    EXPECT_LT((P - P_ref.cast<double>()).norm(), 1e-12 * P_ref.cast<double>().norm()) << trial;

    // at |H| = 1e-8 the density is linear elasticity to relative O(|H|)
    const sim::Mat3 h = 1e-8 * H0;
    const sim::Mat3 strain = 0.5 * (h + h.transpose());
    const double psi_linear = 0.5 * nh.lambda * strain.trace() * strain.trace() + nh.mu * strain.squaredNorm();
    const sim::Mat3 P_linear = nh.lambda * strain.trace() * sim::Mat3::Identity() + 2 * nh.mu * strain;
    EXPECT_NEAR(nh.energy_of_displacement(h) / psi_linear, 1.0, 1e-6) << trial;
    EXPECT_LT((nh.stress_of_displacement(h) - P_linear).norm(), 1e-6 * P_linear.norm()) << trial;
  }
}

// the reduced objective's gradient and Hessian against central differences
TEST(Simulator, GradientAndHessianMatchFiniteDifferences) {
  for (const sim::VolumetricMode volumetric : {sim::VolumetricMode::Projected, sim::VolumetricMode::Pointwise}) {  // the two elastic code paths
    sim::SimulatorOptions o;
    o.gravity = {0, -9.81, 0};
    o.use_modes = 6;
    o.solver.volumetric = volumetric;
    sim::Simulator S(free_modes(), o);
    S.add_held(geometry::Region::half_space({1, 0, 0}, 0.1));  // penalty (free-boundary modes)
    Points ground_samples = fft::random_points(50, {0, 0, 0}, {2, 0.5, 0.5});
    sim::GroundContact ground;  // a wide barrier band: gaps 0.3-0.8 m, about half of them within it
    ground.offset = -0.3;
    ground.distance = 0.5;
    S.set_ground(ground, ground_samples);
    std::mt19937 gen(5);
    std::normal_distribution<double> n(0, 0.02);
    sim::HandleMatrix Z(3, 4 * S.handles());
    for (long i = 0; i < Z.size(); ++i) Z.data()[i] = n(gen);
    const fft::FdErrors e = fft::objective_fd_errors(S, Z, 5);
    ASSERT_GT(e.gradient_scale, 1.0) << option_name(volumetric);
    EXPECT_LT(e.gradient, 1e-5 * e.gradient_scale) << option_name(volumetric);
    EXPECT_LT(e.hessian, 1e-5 * e.hessian_scale) << option_name(volumetric);
  }
}

// the exact Hessian is assembled from its structure (mu I + beta g g^T + c d2J); under a rigid
// rotation every point's 9 x 9 Hessian is positive semi-definite, so the projected per-point
// assembly (an independent code path) must give the same matrix
TEST(Simulator, StructuredHessianMatchesThePerPointAssemblyUnderRotation) {
  for (const sim::VolumetricMode volumetric : {sim::VolumetricMode::Pointwise, sim::VolumetricMode::Projected}) {
    sim::SimulatorOptions o;
    o.is_static = true;
    o.solver.volumetric = volumetric;
    sim::Simulator S(free_modes(), o);
    const double c = free_modes().weights(0, 0);
    const sim::Mat3 R = Eigen::AngleAxisd(0.9, Eigen::Vector3d(0.2, 1, -0.6).normalized()).toRotationMatrix();
    sim::HandleMatrix Z = sim::HandleMatrix::Zero(3, 4 * S.handles());
    Z.block<3, 3>(0, 0) = (R - sim::Mat3::Identity()) / c;
    MatrixX exact, projected;
    S.objective(Z, nullptr, &exact, false);
    S.objective(Z, nullptr, &projected, true);
    ASSERT_GT(exact.norm(), 1.0) << option_name(volumetric);
    EXPECT_LT((exact - projected).cwiseAbs().maxCoeff(), 1e-9 * exact.cwiseAbs().maxCoeff()) << option_name(volumetric);
    EXPECT_LT((exact - exact.transpose()).cwiseAbs().maxCoeff(), 1e-12 * exact.cwiseAbs().maxCoeff()) << option_name(volumetric);
  }
}

// any rigid motion of a free-boundary body costs no elastic energy and no elastic force
TEST(Simulator, RigidMotionHasZeroElasticEnergyAndForce) {
  sim::SimulatorOptions o;
  o.is_static = true;  // no inertia, no gravity: the objective is the elastic energy
  sim::Simulator S(free_modes(), o);
  const double c = free_modes().weights(0, 0);  // the constant mode's value
  const sim::Mat3 R = Eigen::AngleAxisd(1.3, Eigen::Vector3d(0.3, -1, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(0.4, -2, 7);
  sim::HandleMatrix Z = sim::HandleMatrix::Zero(3, 4 * S.handles());
  Z.block<3, 3>(0, 0) = (R - sim::Mat3::Identity()) / c;
  Z.col(3) = t / c;
  sim::HandleMatrix G;
  const double E = S.objective(Z, &G, nullptr);
  // scale: the energy and force of a 1% stretch
  sim::HandleMatrix Zs = sim::HandleMatrix::Zero(3, 4 * S.handles());
  Zs(0, 0) = 0.01 / c;
  sim::HandleMatrix Gs;
  const double Es = S.objective(Zs, &Gs, nullptr);
  ASSERT_GT(Es, 0);
  EXPECT_LT(std::abs(E), 1e-9 * Es);
  EXPECT_LT(G.norm(), 1e-8 * Gs.norm());
  // and the skinned positions are the rigid motion
  const Points X = fft::random_points(20, {0, 0, 0}, {2, 0.5, 0.5});
  const Points x = S.skin(X).positions(Z);
  for (long i = 0; i < X.rows(); ++i) EXPECT_LT((x.row(i).transpose() - (R * X.row(i).transpose() + t)).norm(), 1e-10);
}

TEST(Simulator, ReducedMassIsSymmetricPositiveDefinite) {
  sim::Simulator S(free_modes(), {});
  const MatrixX& M = S.reduced_mass();
  EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-12 * M.cwiseAbs().maxCoeff());
  Eigen::SelfAdjointEigenSolver<MatrixX> eig(M);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
}

// free fall: implicit Euler's own discrete solution x_n = x0 + n h v0 + h^2 g n(n+1)/2, to rounding,
// which differs from x0 + v0 t + g t^2 / 2 by g h t / 2 (first order in h)
TEST(Simulator, FreeFallMatchesImplicitEulerExactly) {
  sim::SimulatorOptions o;
  o.gravity = {0, -9.81, 0};
  o.initial_velocity = {1.5, 2.0, -0.5};
  o.time_step = 0.01;
  sim::Simulator S(free_modes(), o);
  const Points X = fft::random_points(10, {0, 0, 0}, {2, 0.5, 0.5});
  const auto sk = S.skin(X);
  const int n = 50;
  for (int i = 0; i < n; ++i) ASSERT_TRUE(S.step().converged);
  const double h = o.time_step, t = n * h;
  const Eigen::Vector3d discrete = n * h * o.initial_velocity + h * h * o.gravity * n * (n + 1) / 2.0;
  const Points x = sk.positions(S.state());
  for (long i = 0; i < X.rows(); ++i)
    EXPECT_LT((x.row(i) - X.row(i) - discrete.transpose()).norm(), 1e-9 * discrete.norm());
  const Eigen::Vector3d exact = t * o.initial_velocity + 0.5 * t * t * o.gravity;
  EXPECT_NEAR((discrete - exact).norm(), 0.5 * 9.81 * h * t, 1e-12);
}

// dynamics keeps a factorisation over steps and corrects it with L-BFGS pairs, from a predicted
// warm start: the trajectory must be the one of fresh Newton at every iteration (to the solver
// tolerance), with far fewer factorisations than steps
TEST(Simulator, QuasiNewtonReuseFollowsFreshNewton) {
  Points tip(1, 3);
  tip << 2, 0.25, 0.25;
  Eigen::Vector3d x[3];
  int factorizations[3] = {0, 0, 0}, iterations[3] = {0, 0, 0};
  const int steps = 40;
  for (int variant = 0; variant < 3; ++variant) {
    sim::SimulatorOptions o;
    o.gravity = {0, -9.81, 0};
    o.solver.reuse_hessian = variant > 0;              // 0: fresh Newton, exact Hessian each iteration
    o.solver.quasi_newton_pairs = variant == 2 ? 8 : 0;  // 1: plain reuse, 2: reuse + L-BFGS
    // the variants agree to the stopping rule's size: pin it at 1e-9 L so that the bound below
    // (1e-6 of the sag) tests the reuse and not the automatic dynamic tolerance (1e-6 L)
    o.solver.tolerance = sim::kStaticTolerance;
    sim::Simulator S(held_modes(), o);
    S.add_held(geometry::Region::half_space({1, 0, 0}, 0.05));
    const auto sk = S.skin(tip);
    for (int k = 0; k < steps; ++k) {
      const auto r = S.step();
      ASSERT_TRUE(r.converged) << "variant " << variant << " step " << k << ": " << r.message;
      factorizations[variant] += r.factorizations;
      iterations[variant] += r.iterations;
    }
    x[variant] = sk.positions(S.state()).row(0).transpose();
  }
  const double sag = 0.25 - x[0].y();
  ASSERT_GT(sag, 1e-3);
  std::printf("tip sag %.6e m; factorisations fresh / reuse / reuse + L-BFGS: %d / %d / %d; iterations %d / %d / %d\n",
              sag, factorizations[0], factorizations[1], factorizations[2], iterations[0], iterations[1], iterations[2]);
  EXPECT_LT((x[1] - x[0]).norm(), 1e-6 * sag);
  EXPECT_LT((x[2] - x[0]).norm(), 1e-6 * sag);
  EXPECT_LT(factorizations[2], factorizations[1]);
  EXPECT_LT(factorizations[2], steps / 2);
}

// static bend: converges in few Newton iterations per load step, energy decreasing monotonically
TEST(Simulator, StaticBendConvergesWithMonotoneEnergy) {
  sim::SimulatorOptions o;
  o.is_static = true;
  o.gravity = {0, -9.81, 0};
  sim::Simulator S(held_modes(), o);
  EXPECT_TRUE(S.add_held(geometry::Region::half_space({1, 0, 0}, 0.05)));  // exact: built into the modes
  for (int k = 1; k <= 4; ++k) {
    const auto r = S.solve_static(k / 4.0);
    ASSERT_TRUE(r.converged) << r.message;
    EXPECT_LE(r.iterations, 15);
    for (size_t i = 1; i < r.energy_history.size(); ++i) EXPECT_LE(r.energy_history[i], r.energy_history[i - 1]);
  }
  // held material stays exactly at rest; the tip went down
  const Points held = fft::random_points(30, {0, 0, 0}, {0.05, 0.5, 0.5});
  const auto sh = S.skin(held);
  EXPECT_EQ((sh.positions(S.state()) - held).cwiseAbs().maxCoeff(), 0.0);
  Points tip(1, 3);
  tip << 2, 0.25, 0.25;
  EXPECT_LT(S.skin(tip).positions(S.state())(0, 1), 0.2);
}

// a driven region built into the modes follows its rigid motion exactly
TEST(Simulator, DrivenRegionFollowsPrescribedRotationExactly) {
  const auto driven_region = geometry::Region::half_space({-1, 0, 0}, -1.95);
  const auto ms = small_beam(true, 8, {driven_region});
  sim::SimulatorOptions o;
  o.is_static = true;
  sim::Simulator S(ms, o);
  sim::RigidMotion twist;
  twist.axis = {1, 0, 0};
  twist.center = {0, 0.25, 0.25};
  twist.angle = M_PI / 4;
  const auto [id, exact] = S.add_driven(driven_region, twist);
  ASSERT_TRUE(exact);
  for (int k = 1; k <= 3; ++k) ASSERT_TRUE(S.solve_static(k / 3.0).converged);
  const Points X = fft::random_points(30, {1.95, 0, 0}, {2, 0.5, 0.5});
  const auto [R, t] = twist.at(1.0, true);
  const Points x = S.skin(X).positions(S.state());
  for (long i = 0; i < X.rows(); ++i) EXPECT_LT((x.row(i).transpose() - (R * X.row(i).transpose() + t)).norm(), 1e-12);
  (void)id;
}

TEST(Simulator, PenaltyFallbackIsReported) {
  sim::SimulatorOptions o;
  o.is_static = true;
  sim::Simulator S(free_modes(), o);
  EXPECT_FALSE(S.add_held(geometry::Region::half_space({1, 0, 0}, 0.1)));
  ASSERT_EQ(S.notes().size(), 1u);
  EXPECT_NE(S.notes()[0].find("penalties"), std::string::npos);
}

TEST(Scene, ErrorsNameTheField) {
  auto message = [](const std::string& text) {
    try {
      scene::parse_scene(text, ".", "test.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(R"({"objects": [{"modes": "m.h5", "boundary": [{"type": "held", "regon": {}}]}]})")
                .find("objects[0].boundary[0]"),
            std::string::npos);
  EXPECT_NE(message(R"({"objects": [{"modes": "m.h5", "boundary": [{"type": "held", "region": {"type": "box", "min": [0,0,0], "max": [1,1,1]}, "colour": 1}]}]})")
                .find("unknown field objects[0].boundary[0].colour"),
            std::string::npos);
  EXPECT_NE(message(R"({"time_step": "fast", "objects": [{"modes": "m.h5"}]})").find("time_step must be a number"), std::string::npos);
  EXPECT_NE(message(R"({"objects": [{"modes": "m.h5", "initial_velocity": [1, 2]}]})").find("objects[0].initial_velocity"),
            std::string::npos);
  EXPECT_NE(message(R"({"objects": []})").find("objects must be a non-empty array"), std::string::npos);
  EXPECT_NE(message(R"({"solver": {"tolerance": -1e-6}, "objects": [{"modes": "m.h5"}]})").find("solver.tolerance must be >= 0"),
            std::string::npos);
  EXPECT_NE(message(R"({"integrator": "rk4", "objects": [{"modes": "m.h5"}]})").find("integrator"), std::string::npos);
  EXPECT_NE(message(R"({"objects": [{"modes": "m.h5"}], "gravty": [0, 0, 0]})").find("unknown field gravty"), std::string::npos);
  EXPECT_NE(message("{oops").find("not valid JSON"), std::string::npos);
  EXPECT_NE(message(R"({"objects": [{"modes": "m.h5", "cubature": "nnls"}]})").find("objects[0].cubature must be auto, fitted, grid or full"),
            std::string::npos);
  // a pair's friction names two different objects whose contact is on
  const std::string two = R"("objects": [{"modes": "m.h5"}, {"modes": "m.h5", "contact": false}])";
  EXPECT_NE(message(R"({"contact": {"pairs": [{"objects": [0, 2], "friction": 0.5}]}, )" + two + "}")
                .find("contact.pairs[0].objects [0, 2] must name two different objects, 0 to 1"),
            std::string::npos);
  EXPECT_NE(message(R"({"contact": {"pairs": [{"objects": [0, 1], "friction": 0.5}]}, )" + two + "}")
                .find("contact.pairs[0]: objects[1].contact is false"),
            std::string::npos);
  EXPECT_NE(message(R"({"contact": {"pairs": [{"objects": [0], "friction": 0.5}]}, )" + two + "}").find("contact.pairs[0].objects must be two"),
            std::string::npos);
  EXPECT_NE(message(R"({"contact": {"pairs": [{"objects": [0, 1], "friction": -1}]}, )" + two + "}").find("contact.pairs[0].friction must be"),
            std::string::npos);
  EXPECT_NE(message(R"({"contact": {"pairs": [{"objects": [0, 1], "friction": 1, "mu": 2}]}, )" + two + "}").find("unknown field contact.pairs[0].mu"),
            std::string::npos);
  // the splat previews' camera
  const std::string object = R"("objects": [{"modes": "m.h5"}])";
  EXPECT_NE(message(R"({"output": {"splat_camera": {"position": [0, 0, 1], "target": [0, 0, 0], "fov": 190}}, )" + object + "}")
                .find("output.splat_camera.fov must be between 0 and 180 degrees"),
            std::string::npos);
  EXPECT_NE(message(R"({"output": {"splat_camera": {"position": [0, 0, 1], "target": [0, 0, 0], "size": [640]}}, )" + object + "}")
                .find("output.splat_camera.size must be [width, height]"),
            std::string::npos);
  EXPECT_NE(message(R"({"output": {"splat_camera": {"position": [0, 1, 0], "target": [0, 0, 0]}}, )" + object + "}")
                .find("output.splat_camera.up must not lie along the view"),
            std::string::npos);
  EXPECT_NE(message(R"({"output": {"splat_camera": {"target": [0, 0, 0]}}, )" + object + "}").find("output.splat_camera.position is required"),
            std::string::npos);
}

// a run killed mid-way leaves a trajectory whose finished frames read back
TEST(Scene, TrajectoryIsReadableAfterKill) {
  fft::TempDir dir;
  io::write_mode_file(held_modes(), dir.file("m.h5"));
  std::ofstream(dir.file("scene.json")) << R"({
    "integrator": "implicit_euler", "time_step": 0.01, "frames": 1000000,
    "objects": [{"modes": "m.h5", "boundary": [{"type": "held", "region": {"type": "half_space", "normal": [1, 0, 0], "offset": 0.05}}]}],
    "output": {"trajectory": "t.h5", "mesh_format": "none", "vtu": false}})";
  const std::string ffsim = std::string(FFBUILD_PATH).substr(0, std::string(FFBUILD_PATH).rfind('/')) + "/ffsim";
  const pid_t child = fork();
  if (child == 0) {
    execl(ffsim.c_str(), ffsim.c_str(), dir.file("scene.json").c_str(), "-o", dir.file("out").c_str(), "-q", nullptr);
    _exit(127);
  }
  // wait until some frames are on disk (up to 2 minutes: the sanitized build once needed over
  // 20 s), then kill without warning
  long frames = 0;
  for (int i = 0; i < 1200 && frames < 20; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    try {
      frames = io::read_trajectory(dir.file("out/t.h5")).time.size();
    } catch (const Error&) {
    }
  }
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  const auto t = io::read_trajectory(dir.file("out/t.h5"));
  ASSERT_GE(t.time.size(), 20);
  EXPECT_EQ(t.z.rows(), t.time.size());
  for (long i = 1; i < t.time.size(); ++i) EXPECT_NEAR(t.time(i) - t.time(i - 1), 0.01, 1e-12);
  EXPECT_TRUE(t.z.allFinite());
}

// A writer that has written no frame yet (a run killed during its first step) has already put a
// readable file with zero frames at the target, and nothing else beside it; an earlier file of
// that name is replaced.
TEST(Trajectory, ReadableBeforeTheFirstFrame) {
  fft::TempDir dir;
  const Points probes = Points::Random(4, 3);
  { io::TrajectoryWriter old(dir.file("t.h5"), 24, probes, "{}"); old.append({0.5, VectorX::Zero(24), 0, 0, 0, 1, 0, true, probes}); }
  io::TrajectoryWriter w(dir.file("t.h5"), 24, probes, "{}");
  const auto t = io::read_trajectory(dir.file("t.h5"));
  EXPECT_EQ(t.time.size(), 0);
  EXPECT_EQ(t.z.cols(), 24);
  long entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path)) entries += e.path().filename() != "t.h5";
  EXPECT_EQ(entries, 0) << "a temporary file was left beside the trajectory";
  w.append({0.01, VectorX::Ones(24), 0, 0, 0, 2, 0, true, probes});
  EXPECT_EQ(io::read_trajectory(dir.file("t.h5")).time.size(), 1);
}

// a box dropped on the ground comes to rest on it without crossing it, its motion damped
TEST(Simulator, GroundContactStopsAFallingBox) {
  modes::BuildSettings s;
  s.input = "box:0.5x0.5x0.5";
  s.modes = 6;
  s.kernel_spacing = 0.1;
  s.material = {1e5, 0.3, 500};
  const auto ms = modes::build_modes(s);
  sim::SimulatorOptions o;
  o.gravity = {0, -9.81, 0};
  o.time_step = 0.01;
  sim::Simulator S(ms, o);
  const Points samples = io::box_surface({0, 0, 0}, {0.5, 0.5, 0.5}, 6).V;
  S.set_ground({0, 1, 0}, -0.2, samples);  // the floor 0.2 m below the box
  const auto sk = S.skin(samples);
  double lowest = 1e9;
  for (int i = 0; i < 150; ++i) {
    const auto r = S.step();
    ASSERT_TRUE(r.converged) << i << ": " << r.message;
    lowest = std::min(lowest, sk.positions(S.state()).col(1).minCoeff());
  }
  EXPECT_LT(lowest, -0.19);   // it did fall to the floor
  EXPECT_GT(lowest, -0.2);    // and did not pass through it
  EXPECT_LT(S.kinetic_energy(), 0.05 * 500 * 0.125 * 9.81 * 0.2);  // implicit Euler damps the bounce
}

// two objects in one scene, each with its own trajectory; probes land in /probes/positions
TEST(Scene, TwoObjectsRunAndWriteTheirTrajectories) {
  fft::TempDir dir;
  io::write_mode_file(held_modes(), dir.file("m.h5"));
  std::ofstream(dir.file("probes.txt")) << "# tip and middle\n2 0.25 0.25\n1 0.25 0.25\n";
  std::ofstream(dir.file("scene.json")) << R"({
    "integrator": "static", "load_steps": 3, "gravity": [0, -9.81, 0],
    "objects": [
      {"modes": "m.h5", "probes": "probes.txt",
       "boundary": [{"type": "held", "region": {"type": "half_space", "normal": [1, 0, 0], "offset": 0.05}}]},
      {"modes": "m.h5", "probes": "probes.txt", "rest_transform": {"translation": [0, 0, 2]},
       "boundary": [{"type": "held", "region": {"type": "half_space", "normal": [1, 0, 0], "offset": 0.05}},
                    {"type": "pull", "farthest_from": {"type": "half_space", "normal": [1, 0, 0], "offset": 0.05},
                     "force": [0, 2000, 0]}]}],
    "output": {"trajectory": "t.h5", "mesh_format": "obj", "vtu": true, "png_frames": [-1]}})";
  const auto summary = scene::run_scene(scene::read_scene(dir.file("scene.json")), dir.file("out"));
  EXPECT_EQ(summary.not_converged, 0);
  const auto a = io::read_trajectory(dir.file("out/t_0.h5"));
  const auto b = io::read_trajectory(dir.file("out/t_1.h5"));
  ASSERT_EQ(a.time.size(), 4);
  ASSERT_EQ(b.time.size(), 4);
  ASSERT_EQ(a.probes.back().rows(), 2);
  EXPECT_LT(a.probes.back()(0, 1), 0.25);                     // gravity bends the first down
  EXPECT_GT(b.probes.back()(0, 1), a.probes.back()(0, 1));    // the pull lifts the second
  EXPECT_NEAR(b.probes.front()(0, 2), 2.25, 1e-12);           // rest transform applied
  EXPECT_TRUE(std::filesystem::exists(dir.file("out/object_0.pvd")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("out/meshes/object_1_00003.obj")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("out/object_1_preview_3.png")));
}

TEST(FfsimCli, ExitCodesAndMessages) {
  fft::TempDir dir;
  const std::string ffsim = std::string(FFBUILD_PATH).substr(0, std::string(FFBUILD_PATH).rfind('/')) + "/ffsim";
  auto run = [&](const std::string& args) {
    const std::string cmd = ffsim + " " + args + " > " + dir.file("log.txt") + " 2>&1";
    const int status = std::system(cmd.c_str());
    std::ifstream in(dir.file("log.txt"));
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return std::pair{WIFEXITED(status) ? WEXITSTATUS(status) : -1, text};
  };
  std::ofstream(dir.file("typo.json")) << R"({"objects": [{"modes": "m.h5"}], "time_stepp": 0.01})";
  std::ofstream(dir.file("missing.json")) << R"({"objects": [{"modes": "nowhere.h5"}]})";
  auto [c1, t1] = run(dir.file("typo.json"));
  EXPECT_EQ(c1, 2);
  EXPECT_NE(t1.find("unknown field time_stepp"), std::string::npos) << t1;
  auto [c2, t2] = run(dir.file("missing.json"));
  EXPECT_EQ(c2, 1);
  EXPECT_NE(t2.find("nowhere.h5"), std::string::npos) << t2;
  auto [c3, t3] = run(dir.file("absent.json"));
  EXPECT_EQ(c3, 2);
  EXPECT_NE(t3.find("does not exist"), std::string::npos) << t3;
  EXPECT_EQ(run("--version").first, 0);
  EXPECT_EQ(run("").first, 2);
}

// Forces an engine sets at points move the free body's centre of mass exactly as implicit Euler
// moves a point mass: internal forces cancel, the reduced space holds rigid translation, and the
// reduced mass is exact, so after N steps from rest x_cm = h^2 a N (N + 1) / 2, a = F / M.
TEST(Simulator, PointForcesMoveTheCentreOfMassAsImplicitEulerMovesAPointMass) {
  const auto& ms = free_modes();
  sim::SimulatorOptions o;
  o.use_modes = 6;
  o.cubature = sim::CubatureMethod::Full;
  sim::Simulator S(ms, o);
  const Points at = fft::random_points(7, {0, 0, 0}, {2, 0.5, 0.5}, 21);
  const auto skinned = S.skin(at);
  Points f(7, 3);
  for (long i = 0; i < 7; ++i) f.row(i) = Eigen::RowVector3d(3.0 + i, -2.0 * i, 1.5);
  S.set_point_forces(skinned, f);
  const VectorX mass_q = ms.quadrature.volumes.cwiseProduct(ms.materials.density);
  const double M = mass_q.sum();
  const auto body = S.skin(ms.quadrature.points);
  auto centre = [&] { return Eigen::Vector3d((mass_q.transpose() * body.positions(S.state())).transpose() / M); };
  const Eigen::Vector3d c0 = centre(), a = f.colwise().sum().transpose() / M;
  const int N = 10;
  for (int k = 0; k < N; ++k) ASSERT_TRUE(S.step().converged);
  const Eigen::Vector3d expected = o.time_step * o.time_step * a * (N * (N + 1) / 2.0);
  ASSERT_GT(expected.norm(), 1e-4);
  EXPECT_LT((centre() - c0 - expected).norm(), 1e-6 * expected.norm()) << (centre() - c0).transpose();
  // removing them leaves the velocity: the next step moves the centre by h v_N
  S.set_point_forces(skinned, Points(0, 3));
  const Eigen::Vector3d before = centre();
  ASSERT_TRUE(S.step().converged);
  EXPECT_LT((centre() - before - o.time_step * o.time_step * a * N).norm(), 1e-6 * expected.norm());
  EXPECT_THROW(S.set_point_forces(skinned, Points(3, 3)), Error);
}

// An engine's own energy term enters the objective with its gradient and Hessian: a one-sided
// quadratic wall on a few skinned points (the shape of a contact barrier), checked against
// central differences of the whole objective, and a linear term equal to point forces gives
// the same step as set_point_forces.
TEST(Simulator, EngineEnergyTermsEnterTheObjectiveExactly) {
  sim::SimulatorOptions o;
  o.use_modes = 6;
  sim::Simulator S(free_modes(), o);
  const Points at = fft::random_points(20, {0, 0, 0}, {2, 0.5, 0.5}, 23);
  const auto pts = S.skin(at);
  const double k = 4e4, wall = 0.3;  // pushes points with y < wall up
  S.add_energy_term([&, N4 = 4 * S.handles()](const sim::HandleMatrix& Z, sim::HandleMatrix* g, MatrixX* H) {
    double E = 0;
    for (long i = 0; i < pts.size(); ++i) {
      const double gap = pts.position(Z, i).y() - wall;
      if (gap >= 0) continue;
      E += 0.5 * k * gap * gap;
      if (g) g->row(1) += k * gap * pts.a.col(i).transpose();
      if (H) H->block(N4, N4, N4, N4) += k * pts.a.col(i) * pts.a.col(i).transpose();
    }
    return E;
  });
  std::mt19937 gen(9);
  std::normal_distribution<double> n(0, 0.02);
  sim::HandleMatrix Z(3, 4 * S.handles());
  for (long i = 0; i < Z.size(); ++i) Z.data()[i] = n(gen);
  const fft::FdErrors e = fft::objective_fd_errors(S, Z, 5);
  ASSERT_GT(e.gradient_scale, 1.0);
  EXPECT_LT(e.gradient, 1e-5 * e.gradient_scale);
  EXPECT_LT(e.hessian, 1e-5 * e.hessian_scale);
  // the term is active at Z: without it the objective differs
  sim::Simulator plain(free_modes(), o);
  EXPECT_GT(std::abs(S.objective(Z, nullptr, nullptr) - plain.objective(Z, nullptr, nullptr)), 1e-6);

  Points f(20, 3);
  for (long i = 0; i < 20; ++i) f.row(i) = Eigen::RowVector3d(1.0, 2.0 - 0.1 * i, -0.5);
  sim::Simulator A(free_modes(), o), B(free_modes(), o);
  A.set_point_forces(A.skin(at), f);
  const auto pb = B.skin(at);
  B.add_energy_term([&](const sim::HandleMatrix& Zc, sim::HandleMatrix* g, MatrixX*) {
    double E = 0;
    for (long i = 0; i < pb.size(); ++i) E -= f.row(i).dot(pb.position(Zc, i).transpose());
    if (g) *g -= f.transpose() * pb.a.transpose();
    return E;
  });
  for (int s = 0; s < 5; ++s) {
    ASSERT_TRUE(A.step().converged);
    ASSERT_TRUE(B.step().converged);
  }
  EXPECT_LT((A.state() - B.state()).cwiseAbs().maxCoeff(), 1e-9 * (1 + A.state().cwiseAbs().maxCoeff()));
  EXPECT_GT(A.state().cwiseAbs().maxCoeff(), 1e-4);
}
