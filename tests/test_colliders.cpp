// Rigid colliders (sim/terms/collider_contact_term.hpp) against analytic answers: a block on an
// inclined triangle mesh sticks or slides as Coulomb says, a body thrown into a box's wall stays
// inside it, a moving wall pushes a body without crossing it; the term's derivatives against
// finite differences, and an object that starts inside a collider is refused with where.
#include "test_support.hpp"

#include <Eigen/Geometry>

#include <cmath>

#include "freeform/io/surface_output.hpp"
#include "freeform/sim/simulator.hpp"
#include "objective_fd.hpp"

using namespace freeform;
using sim::HandleMatrix;

namespace {

constexpr double kPi = 3.14159265358979323846;

modes::ModeSet cube(double a, double E, double rho) {
  modes::BuildSettings s;
  char input[64];
  std::snprintf(input, sizeof input, "box:%.17gx%.17gx%.17g", a, a, a);
  s.input = input;
  s.modes = 6;
  s.complete_clusters = true;
  s.kernel_spacing = a / 4;
  s.material = {E, 0.3, rho};
  return modes::build_modes(s);
}

const modes::ModeSet& stiff_cube() { static const auto m = cube(0.5, 1e8, 500); return m; }
Points surface_samples(double a) { return io::box_surface({0, 0, 0}, {a, a, a}, 6).V; }

/// A square of side 2 h in the plane y = 0 of its own frame, n x n cells of two triangles.
geometry::TriangleMesh square(double h, int n) {
  geometry::TriangleMesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  for (int i = 0; i <= n; ++i)
    for (int k = 0; k <= n; ++k) m.V.row(i * (n + 1) + k) << -h + 2 * h * i / n, 0, -h + 2 * h * k / n;
  m.F.resize(2 * n * n, 3);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < n; ++k) {
      const int v = i * (n + 1) + k;
      m.F.row(2 * (i * n + k)) << v, v + 1, v + n + 2;
      m.F.row(2 * (i * n + k) + 1) << v, v + n + 2, v + n + 1;
    }
  return m;
}

/// The mesh with every vertex moved by `pose`.
geometry::TriangleMesh moved(geometry::TriangleMesh m, const Eigen::Isometry3d& pose) {
  for (long i = 0; i < m.V.rows(); ++i) m.V.row(i) = (pose * Eigen::Vector3d(m.V.row(i).transpose())).transpose();
  return m;
}

/// The cube resting on a floor collider y = -gap under gravity tilted by theta (the floor's
/// mesh turned by an arbitrary rotation in its own frame, the pose turning it back), friction
/// mu: the centre's x along the slope after each step of 1/60 s.
std::vector<double> slide(double theta, double mu, int steps) {
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.gravity = 9.81 * Eigen::Vector3d(std::sin(theta), -std::cos(theta), 0);
  sim::Simulator S(ms, o);
  const Eigen::Isometry3d turn(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized()));
  Eigen::Isometry3d pose = turn.inverse();
  pose.pretranslate(Eigen::Vector3d(0.25, -0.25e-3, 0.25));
  sim::ColliderContact c;
  c.friction = mu;
  S.add_collider(moved(square(4, 16), turn), c, surface_samples(0.5), pose, "incline");
  Points centre(1, 3);
  centre << 0.25, 0.25, 0.25;
  const auto probe = S.skin(centre);
  std::vector<double> x;
  for (int k = 0; k < steps; ++k) {
    const auto r = S.step();
    EXPECT_TRUE(r.converged) << k << ": " << r.message;
    EXPECT_GT(S.collider_gap(0), 0) << k;
    x.push_back(probe.positions(S.state())(0, 0));
  }
  return x;
}

}  // namespace

TEST(Colliders, BarrierAndFrictionMatchFiniteDifferences) {
  // a ridge (two faces meeting at an edge) under the cube's bottom, inside a wide barrier band,
  // so that samples meet faces, the edge and its vertices; friction from the step's start
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.use_modes = 6;
  sim::Simulator S(ms, o);
  geometry::TriangleMesh ridge;
  ridge.V.resize(6, 3);
  ridge.V << -1, -0.1, -1, 0.25, -0.02, -1, 1.5, -0.1, -1, -1, -0.1, 1.5, 0.25, -0.02, 1.5, 1.5, -0.1, 1.5;
  ridge.F.resize(4, 3);
  ridge.F << 0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4;
  sim::ColliderContact c;
  c.distance = 0.08;
  c.stiffness = 1e5;
  c.friction = 0.4;
  c.slip_velocity = 0.05;
  S.add_collider(ridge, c, surface_samples(0.5), Eigen::Isometry3d::Identity(), "ridge");
  S.step();  // lags the normal forces with the bottom in the band
  std::mt19937 gen(7);
  std::normal_distribution<double> n(0, 0.004);
  HandleMatrix Z = S.state();
  for (long k = 0; k < Z.size(); ++k) Z.data()[k] += n(gen);
  const fft::FdErrors e = fft::objective_fd_errors(S, Z, 1, 1e-7);
  ASSERT_GT(e.gradient_scale, 1.0);
  EXPECT_LT(e.gradient, 1e-5 * e.gradient_scale);
  EXPECT_LT(e.hessian, 1e-4 * e.hessian_scale);
}

TEST(Colliders, ABlockOnAnInclinedMeshSticksWhenFrictionHoldsIt) {
  // mu = 0.5 > tan(20 deg): over 2 s once settled it moves less than 1e-4 of its size
  const auto x = slide(20 * kPi / 180, 0.5, 150);
  EXPECT_LT(std::abs(x.back() - x[29]), 1e-4 * 0.5) << "moved " << x.back() - x[29] << " m";
}

TEST(Colliders, ABlockOnAnInclinedMeshSlidesWithCoulombsAcceleration) {
  // mu = 0.2 < tan(20 deg): a = g (sin - mu cos) within 2%, across the mesh's triangles
  const double theta = 20 * kPi / 180, mu = 0.2, h = 1.0 / 60;
  const auto x = slide(theta, mu, 90);
  Eigen::MatrixXd A(60, 3);
  Eigen::VectorXd b(60);
  for (int k = 30; k < 90; ++k) {
    const double t = (k + 1) * h;
    A.row(k - 30) << 1, t, t * t;
    b(k - 30) = x[size_t(k)];
  }
  const Eigen::Vector3d coef = A.colPivHouseholderQr().solve(b);
  const double expected = 9.81 * (std::sin(theta) - mu * std::cos(theta));
  EXPECT_NEAR(2 * coef(2) / expected, 1.0, 0.02) << "acceleration " << 2 * coef(2) << " m/s^2, Coulomb " << expected;
  EXPECT_GT(x.back() - x[29], 0.3);  // it slid across several of the mesh's cells
}

TEST(Colliders, ABodyThrownAtAWallStaysInsideTheBox) {
  // an open box (floor and four walls, no lid) around the cube, which is thrown at 10 m/s at a
  // wall 1 m away: a step carries it 17 cm. The walls are axis-aligned planes, so every surface
  // vertex strictly inside the box means every surface triangle is: no surface crosses
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.gravity = {0, -9.81, 0};
  o.initial_velocity = {10, 0, 0};
  sim::Simulator S(ms, o);
  const Eigen::Vector3d lo(-0.3, -0.002, -0.3), hi(1.5, 1.2, 0.8);
  geometry::TriangleMesh closed = io::box_surface(lo, hi, 8), box;
  std::vector<int> kept;
  for (long t = 0; t < closed.F.rows(); ++t) {
    bool lid = true;
    for (int k = 0; k < 3; ++k) lid = lid && std::abs(closed.V(closed.F(t, k), 1) - hi.y()) < 1e-12;
    if (!lid) kept.push_back(int(t));
  }
  box.V = closed.V;
  box.F.resize(long(kept.size()), 3);
  for (size_t k = 0; k < kept.size(); ++k) box.F.row(long(k)) = closed.F.row(kept[k]);
  S.add_collider(box, {}, surface_samples(0.5), Eigen::Isometry3d::Identity(), "box");
  const auto surface = S.skin(io::box_surface({0, 0, 0}, {0.5, 0.5, 0.5}, 12).V);
  double farthest = 0;
  for (int k = 0; k < 60; ++k) {
    const auto r = S.step();
    ASSERT_TRUE(r.converged) << k << ": " << r.message;
    ASSERT_GT(S.collider_gap(0), 0) << k;
    const Points x = surface.positions(S.state());
    for (int d = 0; d < 3; ++d) {
      ASSERT_GT(x.col(d).minCoeff(), lo(d)) << "step " << k << " axis " << d;
      if (d != 1) ASSERT_LT(x.col(d).maxCoeff(), hi(d)) << "step " << k << " axis " << d;
    }
    farthest = std::max(farthest, x.col(0).maxCoeff());
  }
  EXPECT_GT(farthest, hi.x() - 0.01);  // it reached the wall
}

TEST(Colliders, AMovingWallPushesTheBodyWithoutCrossingIt) {
  // a wall at x = -gap moves +x at 0.5 m/s for 1 s, set every step as an engine would; the cube
  // sits on a frictionless floor collider and is pushed along: it travels with the wall
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.gravity = {0, -9.81, 0};
  sim::Simulator S(ms, o);
  Eigen::Isometry3d floor_pose = Eigen::Isometry3d::Identity();
  floor_pose.translation() = Eigen::Vector3d(0.25, -0.25e-3, 0.25);
  S.add_collider(square(3, 12), {}, surface_samples(0.5), floor_pose, "floor");
  const Eigen::Isometry3d upright(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()));  // y = 0 plane -> x = 0 plane
  auto wall_at = [&](double x) {
    Eigen::Isometry3d p = upright;
    p.pretranslate(Eigen::Vector3d(x, 0.25, 0.25));
    return p;
  };
  const double start = -2e-3;
  const int wall = S.add_collider(square(0.6, 6), {}, surface_samples(0.5), wall_at(start), "wall");
  Points centre(1, 3);
  centre << 0.25, 0.25, 0.25;
  const auto probe = S.skin(centre);
  for (int k = 1; k <= 60; ++k) {
    S.set_collider_pose(wall, wall_at(start + 0.5 * k / 60.0));
    const auto r = S.step();
    ASSERT_TRUE(r.converged) << k << ": " << r.message;
    ASSERT_GT(S.collider_gap(wall), 0) << k;
    ASSERT_GT(S.collider_gap(0), 0) << k;
    EXPECT_EQ(S.collider_pose(wall).translation().x(), start + 0.5 * k / 60.0);  // it got where it was sent
  }
  const double travelled = probe.positions(S.state())(0, 0) - 0.25;
  EXPECT_NEAR(travelled, 0.5, 0.01);
  EXPECT_GT(S.collider_force(wall).x(), -1e-9);  // the wall pushes, never pulls
}

TEST(Colliders, AnObjectStartingInsideAClosedColliderIsRefusedWithWhere) {
  sim::SimulatorOptions o;
  sim::Simulator S(stiff_cube(), o);
  const auto block = io::box_surface({-1, -1, -1}, {2, 2, 2}, 2);  // closed, around the whole cube
  try {
    S.add_collider(block, {}, surface_samples(0.5), Eigen::Isometry3d::Identity(), "colliders[1] (crate.obj)");
    FAIL() << "accepted an object starting inside a collider";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("inside colliders[1] (crate.obj)"), std::string::npos) << what;
  }
}
