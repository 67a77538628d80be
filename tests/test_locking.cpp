// The locking-free volumetric energy (modes/pressure_space.hpp, docs/locking.md): exact
// derivatives, rigid-motion invariance, identity with the pointwise law when lambda = 0, and
// the pressure space itself (orthogonal Legendre functions in the principal frame).
#include "test_support.hpp"
#include "objective_fd.hpp"

#include <algorithm>
#include <cctype>
#include <random>
#include <sstream>

#include "freeform/io/mode_file.hpp"
#include "freeform/io/trajectory_file.hpp"
#include "freeform/modes/pressure_space.hpp"
#include "freeform/sim/simulator.hpp"

using namespace freeform;

namespace {
modes::ModeSet beam(double nu, int m = 8, double E = 1e5, bool held = false) {
  modes::BuildSettings s;
  s.input = "box:2x0.5x0.5";
  s.modes = m;
  s.kernel_spacing = 0.125;
  s.material = {E, nu, 1000};
  if (held) s.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.05)};  // boundary-aware modes
  return modes::build_modes(s);
}
const modes::ModeSet& beam03() { static const auto m = beam(0.3); return m; }
modes::ModeSet held_beam(int m, double E) { return beam(0.45, m, E, true); }

sim::SimulatorOptions projected(int degree = 2) {
  sim::SimulatorOptions o;
  o.is_static = true;
  o.solver.volumetric = sim::VolumetricMode::Projected;
  o.solver.pressure_degree = degree;
  o.gravity = {0, -9.81, 0};
  return o;
}

sim::HandleMatrix random_state(long handles, double scale, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> n(0, scale);
  sim::HandleMatrix Z(3, 4 * handles);
  for (long i = 0; i < Z.size(); ++i) Z.data()[i] = n(gen);
  return Z;
}
}  // namespace

TEST(PressureSpace, ProjectionReproducesTheSpace) {
  const auto& ms = beam03();
  const modes::PressureSpace p = modes::automatic_pressure_space(ms.quadrature.points, ms.quadrature.volumes, 2);
  // box 2 x 0.5 x 0.5: degree 2 along x, round(2 * 0.25) = 1 across (at least 1), total degree <= 2
  EXPECT_EQ(p.size(), 8);  // 1, x, y, z, x^2, xy, xz, yz
  EXPECT_NEAR(std::abs(p.axes.col(0).x()), 1.0, 1e-9);
  const MatrixX phi = p.evaluate(ms.quadrature.points);
  const VectorX& w = ms.quadrature.volumes;
  const MatrixX G = phi.transpose() * w.asDiagonal() * phi;
  auto project = [&](const VectorX& J) -> VectorX { return phi * G.ldlt().solve(phi.transpose() * w.cwiseProduct(J)); };
  // a field of the space comes back unchanged; one outside it (x^3) does not
  VectorX inside(ms.quadrature.size()), outside(ms.quadrature.size());
  for (long q = 0; q < ms.quadrature.size(); ++q) {
    const Eigen::Vector3d X = ms.quadrature.points.row(q).transpose();
    inside(q) = 1 + 0.3 * X.x() - 0.2 * X.x() * X.x() + 0.1 * X.x() * X.y() - 0.4 * X.z();
    outside(q) = X.x() * X.x() * X.x();
  }
  EXPECT_LT((project(inside) - inside).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_GT((project(outside) - outside).cwiseAbs().maxCoeff(), 1e-2);
  // mass is kept: the projection has the same integral
  EXPECT_NEAR(w.dot(project(outside)), w.dot(outside), 1e-9 * std::abs(w.dot(outside)));
}

// The square beam's equal moments about y and z leave its principal axes to rounding; the frame
// must be the world axes whatever the order the points come in (before: 24 degrees apart between
// two builds, with different half extents and pressure spaces).
TEST(PressureSpace, FrameOfASquareSectionIsTheWorldAxesInAnyPointOrder) {
  geometry::BoxSolid box(Eigen::Vector3d::Zero(), {5, 1, 1});
  const auto q = quadrature::build_grid_quadrature(box, {0.0625, 4});
  const long P = q.points.rows();
  Points reversed = q.points.colwise().reverse();
  const VectorX reversed_volumes = q.volumes.reverse();
  std::mt19937 rng(3);
  std::vector<long> order(static_cast<size_t>(P));
  for (long p = 0; p < P; ++p) order[size_t(p)] = p;
  std::shuffle(order.begin(), order.end(), rng);
  Points shuffled(P, 3);
  VectorX shuffled_volumes(P);
  for (long p = 0; p < P; ++p) shuffled.row(p) = q.points.row(order[size_t(p)]), shuffled_volumes(p) = q.volumes(order[size_t(p)]);
  const auto a = modes::pressure_frame(q.points, q.volumes);
  for (const auto& b : {modes::pressure_frame(reversed, reversed_volumes), modes::pressure_frame(shuffled, shuffled_volumes)}) {
    EXPECT_LT((a.axes - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((b.axes - a.axes).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((b.half_extent - a.half_extent).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_NEAR(a.half_extent(1), a.half_extent(2), 1e-12);
}

TEST(LockingFree, GradientAndHessianMatchFiniteDifferences) {
  sim::Simulator S(beam03(), projected());
  const sim::HandleMatrix Z = random_state(S.handles(), 0.05, 11);
  const fft::FdErrors e = fft::objective_fd_errors(S, Z, 3);
  ASSERT_GT(e.gradient_scale, 1.0);
  EXPECT_LT(e.gradient, 1e-5 * e.gradient_scale);
  EXPECT_LT(e.hessian, 1e-5 * e.hessian_scale);
}

TEST(LockingFree, RigidMotionCostsNothing) {
  sim::SimulatorOptions o = projected();
  o.gravity.setZero();
  sim::Simulator S(beam03(), o);
  const double c = beam03().weights(0, 0);
  const sim::Mat3 R = Eigen::AngleAxisd(2.1, Eigen::Vector3d(1, 0.4, -0.3).normalized()).toRotationMatrix();
  sim::HandleMatrix Z = sim::HandleMatrix::Zero(3, 4 * S.handles());
  Z.block<3, 3>(0, 0) = (R - sim::Mat3::Identity()) / c;
  Z.col(3) = Eigen::Vector3d(1, 2, 3) / c;
  sim::HandleMatrix G, Gs;
  const double E = S.objective(Z, &G, nullptr);
  sim::HandleMatrix Zs = sim::HandleMatrix::Zero(3, 4 * S.handles());
  Zs(0, 0) = 0.01 / c;  // a 1% stretch, for scale
  const double Es = S.objective(Zs, &Gs, nullptr);
  ASSERT_GT(Es, 0);
  EXPECT_LT(std::abs(E), 1e-9 * Es);
  EXPECT_LT(G.norm(), 1e-8 * Gs.norm());
}

TEST(LockingFree, IdenticalToPointwiseWhenLambdaIsZero) {
  const auto ms = beam(0.0, 6);
  sim::SimulatorOptions pw = projected();
  pw.solver.volumetric = sim::VolumetricMode::Pointwise;
  sim::Simulator A(ms, projected()), B(ms, pw);
  const sim::HandleMatrix Z = random_state(A.handles(), 0.05, 3);
  sim::HandleMatrix Ga, Gb;
  const double Ea = A.objective(Z, &Ga, nullptr), Eb = B.objective(Z, &Gb, nullptr);
  EXPECT_DOUBLE_EQ(Ea, Eb);
  EXPECT_EQ((Ga - Gb).cwiseAbs().maxCoeff(), 0.0);
}

TEST(LockingFree, StaticSolveConvergesQuadraticallyAndIsSofterThanLocked) {
  // held beam under gravity, nu = 0.45: Newton needs no more iterations with the projected
  // energy than with the pointwise one (no spurious soft modes), and bends further (less locked)
  const auto ms = held_beam(16, 1e6);
  double tip[2];
  int iterations[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    sim::SimulatorOptions o = projected(-1);
    if (k == 1) o.solver.volumetric = sim::VolumetricMode::Pointwise;
    sim::Simulator S(ms, o);
    ASSERT_TRUE(S.add_held(geometry::Region::half_space({1, 0, 0}, 0.05)));
    for (int step = 1; step <= 4; ++step) {
      const sim::StepReport r = S.solve_static(step / 4.0);
      ASSERT_TRUE(r.converged) << r.message;
      std::printf("%s load step %d: %d Newton iterations\n", k == 0 ? "projected" : "pointwise", step, r.iterations);
      iterations[k] += r.iterations;
    }
    Points p(1, 3);
    p << 2, 0.25, 0.25;
    tip[k] = S.skin(p).positions(S.state())(0, 1) - 0.25;
  }
  EXPECT_LT(tip[0], tip[1]);  // deflections are negative: projected bends further
  EXPECT_LE(iterations[0], iterations[1] + 2);
}

// ffbuild stores the pressure space (/pressure); the file round-trips it, ffsim uses it, and a
// file without it (written before) gets the same space computed from its quadrature
TEST(PressureSpace, StoredInTheModeFileAndUsedBySimulation) {
  const modes::ModeSet& ms = beam(0.45, 16);  // degree 2: anisotropic (degree 1 spans the linear fields in any frame)
  ASSERT_FALSE(ms.pressure.empty());
  const long m = ms.weights.cols();
  const modes::PressureSpace computed =
      modes::automatic_pressure_space(ms.quadrature.points, ms.quadrature.volumes, modes::default_pressure_degree(m));
  const Points X = fft::random_points(40, {0, 0, 0}, {2, 0.5, 0.5});
  EXPECT_EQ(ms.pressure.size(), computed.size());
  EXPECT_LT((ms.pressure.evaluate(X) - computed.evaluate(X)).cwiseAbs().maxCoeff(), 1e-12);

  fft::TempDir dir;
  io::write_mode_file(ms, dir.file("m.h5"));
  const modes::ModeSet back = io::read_mode_file(dir.file("m.h5"));
  ASSERT_EQ(back.pressure.size(), ms.pressure.size());
  EXPECT_LT((back.pressure.evaluate(X) - ms.pressure.evaluate(X)).cwiseAbs().maxCoeff(), 1e-14);

  sim::SimulatorOptions o = projected(-1);  // the default degree: the stored space as it is
  const sim::HandleMatrix Z = random_state(m, 0.05, 4);
  auto energy = [&](const modes::ModeSet& modes) { return sim::Simulator(modes, o).objective(Z, nullptr, nullptr); };
  const double E_stored = energy(back);
  modes::ModeSet old_file = back;
  old_file.pressure = {};
  EXPECT_NEAR(energy(old_file), E_stored, 1e-12 * std::abs(E_stored));
  // a different stored frame (the longest and a short axis swapped) changes the energy: it is used
  modes::ModeSet swapped = back;
  swapped.pressure.axes.col(0).swap(swapped.pressure.axes.col(1));
  std::swap(swapped.pressure.half_extent(0), swapped.pressure.half_extent(1));
  swapped.pressure = modes::with_degree(swapped.pressure, modes::default_pressure_degree(m));
  EXPECT_GT(std::abs(energy(swapped) - E_stored), 1e-6 * std::abs(E_stored));
  // a file whose space is not a frame and Legendre degrees is refused, naming the group
  for (int bad = 0; bad < 2; ++bad) {
    modes::ModeSet broken = back;
    if (bad == 0) broken.pressure.axes(0, 0) += 0.1;
    else broken.pressure.exponents[0] = {1000000, 0, 0};
    io::write_mode_file(broken, dir.file("bad.h5"));
    try {
      io::read_mode_file(dir.file("bad.h5"));
      ADD_FAILURE() << "expected freeform::Error for case " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(":/pressure"), std::string::npos) << e.what();
    }
  }
}

namespace {
// ffbench_locking's CSV rows after a header line starting with `header`
std::vector<std::vector<std::string>> csv_rows(const std::string& text, const std::string& header) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text.substr(text.find(header)));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line) && !line.empty() && std::isdigit(static_cast<unsigned char>(line[0]))) {
    std::vector<std::string> cells;
    std::istringstream cs(line);
    for (std::string c; std::getline(cs, c, ',');) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}
}  // namespace

TEST(LockingBench, BestFitIsExactInTheSpaceAndInfSupSpectraAreBounded) {
  // apps/ffbench_locking, the tool behind docs/locking.md's "What limits m = 32". Best fit:
  // a field u = sum_j W_j(X) (A_j X + b_j) of the first 6 modes, written as a reference
  // trajectory, is fitted exactly with 6 modes and not with 3; a field outside the space is
  // fitted to the least-squares value of an explicit design matrix [W_j X_d, W_j] (columns
  // formed here, not by the tool's skin_points). Inf-sup: sigma^2 in [0, 3] ((tr eps)^2 <=
  // 3 eps : eps) and, the degree-d spaces being nested, the smallest non-increasing and the
  // largest non-decreasing with the degree.
  const modes::ModeSet ms = held_beam(6, 1e5);
  fft::TempDir dir;
  io::write_mode_file(ms, dir.file("m.h5"));

  const Points X = fft::random_points(300, {0.1, 0, 0}, {2, 0.5, 0.5}, 3);
  const RowMatrixX W = ms.basis.evaluate(X, 6, false).W;
  std::mt19937 gen(5);
  std::normal_distribution<double> g(0, 0.01);
  MatrixX in_space = MatrixX::Zero(X.rows(), 3);
  for (long j = 0; j < 6; ++j) {
    Eigen::Matrix<double, 3, 4> A;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) A(r, c) = g(gen);
    for (long p = 0; p < X.rows(); ++p)
      in_space.row(p) += W(p, j) * (A.leftCols<3>() * X.row(p).transpose() + A.col(3)).transpose();
  }
  MatrixX outside = MatrixX::Zero(X.rows(), 3);
  for (long p = 0; p < X.rows(); ++p) outside(p, 1) = 0.01 * std::sin(9.0 * X(p, 0)) * std::cos(7.0 * X(p, 2));
  auto reference = [&](const MatrixX& u, const std::string& name) {
    io::TrajectoryWriter t(dir.file(name), 0, X, "{}", "fem");
    io::FrameRecord f;
    f.probes = X;
    t.append(f);
    f.time = 1;
    f.probes = X + u;
    t.append(f);
    return dir.file(name);
  };
  const double L = 2;
  auto best = [&](const std::string& ref, const std::string& modes) {
    const fft::Run r = fft::run_command(fft::tool_path("ffbench_locking") + " " + dir.file("m.h5") + " --reference " +
                                        ref + " --modes " + modes + " --length 2");
    EXPECT_EQ(r.code, 0) << r.output;
    std::vector<double> v;
    for (const auto& row : csv_rows(r.output, "m,best_fit_normalized_mse")) v.push_back(std::stod(row.at(1)));
    return v;
  };
  const double field = in_space.squaredNorm() / double(X.rows()) / (L * L);
  const std::vector<double> fit = best(reference(in_space, "in.h5"), "3 6");
  ASSERT_EQ(fit.size(), 2u);
  EXPECT_GT(fit[0], 1e-3 * field);   // 3 modes cannot make a 6-mode field
  EXPECT_LT(fit[1], 1e-20 * field);  // 6 modes make it exactly (round-off)

  MatrixX D(X.rows(), 24);
  for (long j = 0; j < 6; ++j) {
    for (int d = 0; d < 3; ++d) D.col(4 * j + d) = W.col(j).cwiseProduct(X.col(d));
    D.col(4 * j + 3) = W.col(j);
  }
  const MatrixX residual = D * D.colPivHouseholderQr().solve(outside) - outside;
  const double expected = residual.squaredNorm() / double(X.rows()) / (L * L);
  const std::vector<double> out = best(reference(outside, "out.h5"), "6");
  ASSERT_EQ(out.size(), 1u);
  EXPECT_GT(expected, 1e-3 * outside.squaredNorm() / double(X.rows()) / (L * L));  // not in the space
  EXPECT_NEAR(out[0], expected, 1e-3 * expected);  // the CSV's 4 digits

  const fft::Run r = fft::run_command(fft::tool_path("ffbench_locking") + " " + dir.file("m.h5") + " --inf-sup --max-degree 2");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto rows = csv_rows(r.output, "m,degree,K,sigma2_min");
  ASSERT_EQ(rows.size(), 3u) << r.output;
  double previous_min = 3.001, previous_max = -1;
  for (const auto& row : rows) {
    const double lo = std::stod(row.at(3)), hi = std::stod(row.at(4));
    EXPECT_GE(lo, -1e-3) << row.at(1);
    EXPECT_LE(hi, 3.001) << row.at(1);
    EXPECT_LE(lo, previous_min + 1e-3) << row.at(1);
    EXPECT_GE(hi, previous_max - 1e-3) << row.at(1);
    previous_min = lo, previous_max = hi;
  }
  // free-boundary modes have rigid motions: a clear error, not a factorisation of a singular matrix
  modes::BuildSettings free = ms.settings;
  free.held_regions.clear();
  io::write_mode_file(modes::build_modes(free), dir.file("free.h5"));
  const fft::Run bad = fft::run_command(fft::tool_path("ffbench_locking") + " " + dir.file("free.h5") + " --inf-sup");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find("held regions"), std::string::npos) << bad.output;
}
