// Rigid colliders (sim/terms/collider_contact_term.hpp) against analytic answers: a block on an
// inclined triangle mesh sticks or slides as Coulomb says, a body thrown into a box's wall stays
// inside it, a moving wall pushes a body without crossing it; the term's derivatives against
// finite differences, and an object that starts inside a collider is refused with where.
#include "test_support.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "freeform/geometry/triangle_mesh.hpp"
#include "freeform/io/build_config.hpp"
#include "freeform/io/mode_file.hpp"
#include "freeform/pipeline/build.hpp"
#include "freeform/io/surface_output.hpp"
#include "freeform/io/trajectory_file.hpp"
#include "freeform/scene/scene.hpp"
#include "freeform/sim/simulator.hpp"
#include "contact_support.hpp"
#include "objective_fd.hpp"

using namespace freeform;
using sim::HandleMatrix;

namespace {

constexpr double kPi = 3.14159265358979323846;

using fft::stiff_cube;
using fft::surface_samples;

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
  const double a = fft::fitted_acceleration(x, 30, 90, h);
  const double expected = 9.81 * (std::sin(theta) - mu * std::cos(theta));
  EXPECT_NEAR(a / expected, 1.0, 0.02) << "acceleration " << a << " m/s^2, Coulomb " << expected;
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

// a scene with a floor and a keyframed pusher: the collider keys are read, the pusher carries
// the cube along, the trajectory holds the contact forces (the floor's carries the weight), the
// collider meshes are written every frame, and an object starting inside a collider is named
TEST(Colliders, SceneCollidersMoveByKeyframesAndAreWritten) {
  fft::TempDir dir;
  io::write_mode_file(stiff_cube(), dir.file("cube.h5"));
  std::ofstream(dir.file("probes.txt")) << "0 0.25 0.25\n";  // the middle of the face the pusher meets
  io::write_obj(dir.file("floor.obj"), moved(square(2, 4), Eigen::Isometry3d(Eigen::Translation3d(0.25, -2.5e-4, 0.25))));
  const Eigen::Isometry3d upright(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()));
  io::write_obj(dir.file("pusher.obj"), moved(square(0.6, 3), upright));
  auto scene_json = [&](double start_x) {
    std::ostringstream s;
    s << R"({"frames": 30, "gravity": [0, -9.81, 0], "objects": [{"modes": "cube.h5", "probes": "probes.txt"}],
      "contact": {"friction": 0.0},
      "colliders": [{"mesh": "floor.obj"},
                    {"mesh": "pusher.obj", "keyframes": [{"time": 0, "translation": [)" << start_x << R"(, 0.25, 0.25]},
                                                        {"time": 0.5, "translation": [)" << start_x + 0.2 << R"(, 0.25, 0.25]}]}],
      "output": {"mesh_format": "obj", "vtu": true}})";
    std::ofstream(dir.file("scene.json")) << s.str();
    return scene::read_scene(dir.file("scene.json"));
  };
  const scene::Scene sc = scene_json(-3e-3);
  ASSERT_EQ(sc.colliders.size(), 2u);
  ASSERT_EQ(sc.colliders[1].keyframes.size(), 2u);
  EXPECT_NEAR(scene::collider_pose_at(sc.colliders[1], 0.25).translation().x(), -3e-3 + 0.1, 1e-12);
  EXPECT_NEAR(scene::collider_pose_at(sc.colliders[1], 9.0).translation().x(), -3e-3 + 0.2, 1e-12);  // held after the last
  const auto summary = scene::run_scene(sc, dir.file("out"));
  EXPECT_EQ(summary.not_converged, 0);
  const io::Trajectory t = io::read_trajectory(dir.file("out/trajectory.h5"));
  ASSERT_EQ(t.contact_bodies.size(), 2u);
  EXPECT_EQ(t.contact_bodies[1], "colliders[1] (pusher.obj)");
  ASSERT_EQ(t.contact_forces.size(), 31u);
  const double weight = 500 * 0.125 * 9.81;
  EXPECT_NEAR(t.contact_forces.back()(0, 1) / weight, 1.0, 0.05);  // the floor carries it (it is still accelerating)
  double most = 0, least = 0;
  for (const auto& f : t.contact_forces) {
    most = std::max(most, f(1, 0));
    least = std::min(least, f(1, 0));
  }
  EXPECT_GT(most, 1.0);      // the pusher pushed +x
  EXPECT_GT(least, -1e-9);   // and never pulled
  // the cube's back face ends ahead of the pusher's final place (x = 0.197): carried, not crossed
  ASSERT_EQ(t.probes.size(), 31u);
  EXPECT_GT(t.probes.back()(0, 0), -3e-3 + 0.2);
  EXPECT_TRUE(std::filesystem::exists(dir.file("out/meshes/collider_1_00030.obj")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("out/collider_1.pvd")));
  try {
    scene::run_scene(scene_json(0.1), dir.file("out2"));  // the pusher starts through the cube
    FAIL() << "ran a scene whose object starts through a collider";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("objects[0]"), std::string::npos) << what;
    EXPECT_NE(what.find("colliders[1] (pusher.obj)"), std::string::npos) << what;
  }
}

namespace {
/// Whether p is inside the closed mesh, by the parity of a ray's crossings (a method apart from
/// the winding number the collider term uses); the ray's direction is generic.
bool inside_by_ray(const geometry::TriangleMesh& m, const Eigen::Vector3d& p) {
  const Eigen::Vector3d dir = Eigen::Vector3d(0.5773, 0.5774, 0.5775).normalized();
  int crossings = 0;
  for (long t = 0; t < m.F.rows(); ++t) {
    const Eigen::Vector3d a = m.V.row(m.F(t, 0)).transpose(), b = m.V.row(m.F(t, 1)).transpose(), c = m.V.row(m.F(t, 2)).transpose();
    const Eigen::Vector3d e1 = b - a, e2 = c - a, h = dir.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-14) continue;
    const Eigen::Vector3d s = p - a;
    const double u = s.dot(h) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = dir.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    if (e2.dot(q) / det > 0) ++crossings;
  }
  return crossings % 2 == 1;
}
}  // namespace

// the bundled arm scene (data/scenes/arm_sweep.json) as the quick start runs it: every step
// converges, the cow ends on the ground below the table, and in every written frame no vertex of
// the cow's surface is inside the table or an arm link (posed as the frame's meshes)
TEST(Colliders, BundledArmSweepsTheCowOffTheTableWithoutEnteringAnything) {
  fft::TempDir dir;
  const std::string scenes = std::string(FREEFORM_SOURCE_DIR) + "/data/scenes/";
  modes::BuildSettings settings = io::read_build_config(scenes + "spot_small_modes.json", {});
  io::write_mode_file(pipeline::build(settings), dir.file("spot_small_modes.h5"));
  scene::Scene sc = scene::read_scene(scenes + "arm_sweep.json");
  sc.objects[0].modes = dir.file("spot_small_modes.h5");
  sc.output.vtu = false;
  sc.output.png_frames.clear();
  sc.output.every = 10;
  const auto summary = scene::run_scene(sc, dir.file("out"));
  EXPECT_EQ(summary.not_converged, 0);
  long checked = 0;
  for (long f = 0; f <= 180; f += 10) {
    char name[64];
    std::snprintf(name, sizeof name, "object_%05ld.obj", f);
    const auto cow = geometry::read_triangle_mesh(dir.file("out/meshes/" + std::string(name)));
    for (int k = 0; k < 3; ++k) {
      std::snprintf(name, sizeof name, "collider_%d_%05ld.obj", k, f);
      const auto collider = geometry::read_triangle_mesh(dir.file("out/meshes/" + std::string(name)));
      const Eigen::Vector3d lo = collider.V.colwise().minCoeff().transpose(), hi = collider.V.colwise().maxCoeff().transpose();
      for (long v = 0; v < cow.V.rows(); ++v) {
        const Eigen::Vector3d p = cow.V.row(v).transpose();
        if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
        ASSERT_FALSE(inside_by_ray(collider, p)) << "frame " << f << ": a vertex of the cow is inside " << name;
        ++checked;
      }
    }
    if (f == 180) EXPECT_LT(cow.V.col(1).maxCoeff(), -0.1);  // off the table (top at 0), on the ground at -1
  }
  EXPECT_GT(checked, 1000);  // vertices near the colliders were tested
}
