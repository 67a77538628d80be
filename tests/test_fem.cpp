// The FEM reference checked against independent answers: exact volumes and node counts, the
// discrete free fall of implicit Euler, finite differences of its energy, linear beam theory,
// convergence under refinement, and CGAL's mesh of a real shape against the surface volume.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sys/wait.h>

#include "freeform/fem/fem_solver.hpp"
#include "freeform/fem/tet_locator.hpp"
#include "freeform/fem/tet_mesh.hpp"
#include "freeform/geometry/mesh_solid.hpp"
#include "freeform/geometry/triangle_mesh.hpp"
#include "test_support.hpp"

namespace ff = freeform;
using ff::fem::FemOptions;
using ff::fem::FemSolver;

namespace {
ff::fem::QuadraticTetMesh beam_mesh(double h) {
  const auto xs = ff::fem::planes_with(0, 5, h, {0.1, 4.9});
  const auto ys = ff::fem::planes_with(0, 1, h, {});
  return ff::fem::elevate_to_quadratic(ff::fem::structured_box_mesh(xs, ys, ys));
}

ff::material::Material beam_material(double nu) {
  ff::material::Material m;
  m.youngs = 5e6;
  m.poisson = nu;
  m.density = 1000;
  return m;
}

const ff::geometry::Region kClamp = ff::geometry::Region::half_space(Eigen::Vector3d::UnitX(), 0.1);

/// Tip (5, 0.5, 0.5) displacement of the cantilever under gravity g (static, `steps` load steps).
Eigen::Vector3d tip_displacement(double h, double nu, double g, int steps) {
  FemOptions opt;
  opt.gravity = Eigen::Vector3d(0, -g, 0);
  FemSolver fem(beam_mesh(h), beam_material(nu), {}, opt);
  fem.add_held(kClamp);
  for (int s = 1; s <= steps; ++s) EXPECT_TRUE(fem.solve_static(double(s) / steps).converged);
  ff::Points tip(1, 3);
  tip << 5, 0.5, 0.5;
  return (fem.positions(tip) - tip).row(0).transpose();
}
}  // namespace

TEST(FemMesh, StructuredBoxHasItsVolumeAndPlanes) {
  const auto xs = ff::fem::planes_with(0, 5, 0.5, {0.1, 4.9});
  ASSERT_EQ(xs.size(), 13u);  // 0, 0.1, 10 cells over [0.1, 4.9], 5
  EXPECT_DOUBLE_EQ(xs[1], 0.1);
  EXPECT_DOUBLE_EQ(xs[11], 4.9);
  const auto ys = ff::fem::planes_with(0, 1, 0.5, {});
  const ff::fem::TetMesh lin = ff::fem::structured_box_mesh(xs, ys, ys);
  EXPECT_EQ(lin.tets.rows(), 6 * 12 * 2 * 2);
  EXPECT_NEAR(ff::fem::total_volume(lin), 5.0, 1e-12);
  for (long t = 0; t < lin.tets.rows(); ++t)
    EXPECT_GT(ff::fem::tet_volume(lin.vertices.row(lin.tets(t, 0)), lin.vertices.row(lin.tets(t, 1)),
                                  lin.vertices.row(lin.tets(t, 2)), lin.vertices.row(lin.tets(t, 3))), 0);
  // a conforming quadratic mesh of a structured grid has a node at every half-cell point
  const ff::fem::QuadraticTetMesh q = ff::fem::elevate_to_quadratic(lin);
  EXPECT_EQ(q.nodes.rows(), (2 * 12 + 1) * 5 * 5);
}

TEST(FemMesh, LocatorFindsTheContainingTet) {
  const ff::fem::TetMesh lin = ff::fem::structured_box_mesh(ff::fem::planes_with(0, 2, 0.3, {}),
                                                            ff::fem::planes_with(0, 1, 0.3, {}), ff::fem::planes_with(0, 1, 0.3, {}));
  const ff::fem::TetLocator locator(lin.vertices, lin.tets);
  const ff::Points X = fft::random_points(500, Eigen::Vector3d::Zero(), Eigen::Vector3d(2, 1, 1));
  for (long i = 0; i < X.rows(); ++i) {
    const ff::fem::TetLocation loc = locator.locate(X.row(i).transpose());
    ASSERT_GE(loc.tet, 0);
    EXPECT_EQ(loc.outside, 0);
    EXPECT_GE(loc.barycentric.minCoeff(), -1e-12);
    Eigen::Vector3d back = Eigen::Vector3d::Zero();
    for (int c = 0; c < 4; ++c) back += loc.barycentric(c) * lin.vertices.row(lin.tets(loc.tet, c)).transpose();
    EXPECT_LT((back - X.row(i).transpose()).norm(), 1e-12);
  }
}

TEST(FemSolver, FreeFallIsImplicitEulersDiscreteSolution) {
  // no supports: gravity moves the body rigidly, x_{n+1} = x_n + h (v_n + h g), whatever the
  // mesh, if the consistent mass and the gravity load agree (int rho N_a g = g * sum_b M_ab)
  FemOptions opt;
  opt.is_static = false;
  opt.time_step = 0.05;
  opt.gravity = Eigen::Vector3d(0, -9.81, 0);
  opt.initial_velocity = Eigen::Vector3d(1, 0, 0);
  FemSolver fem(beam_mesh(0.5), beam_material(0.45), {}, opt);
  ff::Points probe(2, 3);
  probe << 2.5, 0.5, 0.5, 0.3, 0.9, 0.1;
  Eigen::Vector3d v = opt.initial_velocity, shift = Eigen::Vector3d::Zero();
  for (int n = 0; n < 10; ++n) {
    ASSERT_TRUE(fem.step().converged);
    v += opt.time_step * opt.gravity;
    shift += opt.time_step * v;
  }
  const ff::Points x = fem.positions(probe);
  for (long i = 0; i < probe.rows(); ++i)
    EXPECT_LT((x.row(i) - probe.row(i) - shift.transpose()).norm(), 1e-9) << "probe " << i;
}

TEST(FemSolver, GradientMatchesFiniteDifferences) {
  FemOptions opt;
  opt.gravity = Eigen::Vector3d(0, -9.81, 0);
  FemSolver fem(beam_mesh(0.5), beam_material(0.45), {}, opt);
  fem.add_held(kClamp);
  fem.add_pull(ff::geometry::Region::box(Eigen::Vector3d(4.5, 0, 0), Eigen::Vector3d(5, 1, 1)), Eigen::Vector3d(0, 0, 2e4));
  ASSERT_TRUE(fem.solve_static(0.5).converged);
  ff::Points X = fem.deformed_nodes();
  const ff::Points noise = fft::random_points(X.rows(), Eigen::Vector3d::Constant(-0.05), Eigen::Vector3d::Constant(0.05));
  ff::Points g;
  fem.objective(X, &g);
  X += noise.cwiseProduct((g.rowwise().norm().array() > 0).cast<double>().replicate<1, 3>().matrix());  // move free nodes only
  fem.objective(X, &g);
  const ff::Points dir = fft::random_points(X.rows(), Eigen::Vector3d::Constant(-1), Eigen::Vector3d::Constant(1))
                             .cwiseProduct((g.rowwise().norm().array() > 0).cast<double>().replicate<1, 3>().matrix());
  const double eps = 1e-6;
  const double fd = (fem.objective(X + eps * dir, nullptr) - fem.objective(X - eps * dir, nullptr)) / (2 * eps);
  const double exact = g.cwiseProduct(dir).sum();
  EXPECT_NEAR(fd, exact, 1e-6 * std::abs(exact));
}

TEST(FemSolver, SmallLoadCantileverMatchesTimoshenkoBeamTheory) {
  // nu = 0 (no Poisson effect at the clamp), load small enough to be linear: w = q L^4/(8 E I)
  // + q L^2/(2 kappa G A), free length L = 4.9 beyond the held slab
  const double g = 0.0981, L = 4.9, E = 5e6, I = 1.0 / 12, A = 1, G = E / 2, kappa = 5.0 / 6;
  const double q = 1000 * g * A;
  const double w = q * std::pow(L, 4) / (8 * E * I) + q * L * L / (2 * kappa * G * A);
  const Eigen::Vector3d u = tip_displacement(0.25, 0.0, g, 1);
  EXPECT_NEAR(-u.y(), w, 0.02 * w) << "FEM " << -u.y() << " m, Timoshenko " << w << " m";
}

TEST(FemSolver, TipConvergesUnderRefinement) {
  // the paper's bend (nu = 0.45, full gravity): successive refinements change the tip less
  const double t2 = tip_displacement(1.0 / 2, 0.45, 9.81, 4).y();
  const double t3 = tip_displacement(1.0 / 3, 0.45, 9.81, 4).y();
  const double t4 = tip_displacement(1.0 / 4, 0.45, 9.81, 4).y();
  EXPECT_LT(std::abs(t4 - t3), std::abs(t3 - t2)) << t2 << " " << t3 << " " << t4;
  EXPECT_LT(std::abs(t4 - t3), 0.01 * std::abs(t4));
  EXPECT_NEAR(t4, -1.586, 0.03);  // the converged FEM tip of METHOD.md section 7
}

TEST(FemMesh, CgalMeshOfARealShapeHasItsVolume) {
  const std::string path = std::string(FREEFORM_SOURCE_DIR) + "/data/meshes/spot.obj";
  const ff::geometry::TriangleMesh surface = ff::geometry::read_triangle_mesh(path);
  const auto solid = ff::geometry::make_mesh_solid(surface, "spot");
  // the tet mesh is an inscribed approximation of the curved surface: its volume error must
  // fall as the mesh is refined, and be small at the finer size
  double previous_error = 1;
  for (double divisions : {8.0, 16.0, 32.0}) {
    const double size = solid->bounds().longest_side() / divisions;
    const ff::fem::TetMesh mesh = ff::fem::mesh_closed_surface(surface, size, size / 10);
    ASSERT_GT(mesh.tets.rows(), 100);
    for (long t = 0; t < mesh.tets.rows(); ++t)
      ASSERT_GT(ff::fem::tet_volume(mesh.vertices.row(mesh.tets(t, 0)), mesh.vertices.row(mesh.tets(t, 1)),
                                    mesh.vertices.row(mesh.tets(t, 2)), mesh.vertices.row(mesh.tets(t, 3))), 0);
    const double error = std::abs(ff::fem::total_volume(mesh) / solid->enclosed_volume() - 1);
    std::printf("spot at L/%g: %ld tets, volume error %.4f\n", divisions, long(mesh.tets.rows()), error);
    EXPECT_LT(error, previous_error);
    previous_error = error;
  }
  EXPECT_LT(previous_error, 0.01);
}

TEST(FfrefCli, ExitCodesAndMessages) {
  fft::TempDir dir;
  const std::string bin = std::string(FFBUILD_PATH).substr(0, std::string(FFBUILD_PATH).rfind('/'));
  auto run = [&](const std::string& tool, const std::string& args) {
    const std::string cmd = bin + "/" + tool + " " + args + " > " + dir.file("log.txt") + " 2>&1";
    const int status = std::system(cmd.c_str());
    std::ifstream in(dir.file("log.txt"));
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return std::pair{WIFEXITED(status) ? WEXITSTATUS(status) : -1, text};
  };
  // a small beam's modes, then scenes the reference must refuse
  ASSERT_EQ(run("ffbuild", "box:1x0.25x0.25 -m 4 -E 1e5 --held halfspace:1,0,0,0.05 -o " + dir.file("m.h5") + " -q").first, 0);
  std::ofstream(dir.file("probes.txt")) << "1 0.125 0.125\n0.5 0.125 0.125\n";
  std::ofstream(dir.file("ground.json")) << R"({"objects": [{"modes": "m.h5"}], "ground": {"normal": [0, 1, 0], "offset": -1}, "frames": 2})";
  std::ofstream(dir.file("noprobes.json")) << R"({"integrator": "static", "load_steps": 1, "objects": [{"modes": "m.h5"}]})";
  std::ofstream(dir.file("bend.json"))
      << R"({"integrator": "static", "load_steps": 2, "objects": [{"modes": "m.h5", "probes": "probes.txt",
             "boundary": [{"type": "held", "region": {"type": "half_space", "normal": [1, 0, 0], "offset": 0.05}}]}],
             "output": {"mesh_format": "none", "vtu": false}})";
  auto [c1, t1] = run("ffref", dir.file("ground.json") + " -o " + dir.file("o1"));
  EXPECT_EQ(c1, 1);
  EXPECT_NE(t1.find("ground contact"), std::string::npos) << t1;
  auto [c2, t2] = run("ffcompare", dir.file("noprobes.json") + " -o " + dir.file("o2"));
  EXPECT_EQ(c2, 2);
  EXPECT_NE(t2.find("probes"), std::string::npos) << t2;
  EXPECT_EQ(run("ffref", dir.file("absent.json")).first, 2);
  // a good scene: both tools succeed and ffcompare prints the metric with N and L
  auto [c3, t3] = run("ffcompare", dir.file("bend.json") + " -o " + dir.file("o3") + " --fem-size 0.125 --json " + dir.file("c.json"));
  EXPECT_EQ(c3, 0) << t3;
  EXPECT_NE(t3.find("normalized MSE"), std::string::npos) << t3;
  EXPECT_NE(t3.find("N = 2, L = 1 m"), std::string::npos) << t3;
  EXPECT_TRUE(std::filesystem::exists(dir.file("c.json")));
}
