#include "test_support.hpp"

using namespace freeform;

TEST(Quadrature, BoxVolumeIsExactAndPointsInside) {
  geometry::BoxSolid box({0, 0, 0}, {5, 1, 1});
  // a spacing that does not divide the sides: partial cells at the far faces
  const auto q = quadrature::build_grid_quadrature(box, {0.07, 4});
  EXPECT_NEAR(q.total_volume(), 5.0, 1e-12);
  EXPECT_TRUE((q.points.col(0).array() >= 0).all() && (q.points.col(0).array() <= 5).all());
  EXPECT_TRUE((q.points.col(1).array() >= 0).all() && (q.points.col(1).array() <= 1).all());
}

// cutting along x is exact: the clamp plane x = 0.1 removes exactly 0.1 m^3
TEST(Quadrature, ExcludedHalfSpaceAlongXIsExact) {
  geometry::BoxSolid box({0, 0, 0}, {5, 1, 1});
  const auto held = geometry::Region::half_space({1, 0, 0}, 0.1);
  const auto q = quadrature::build_grid_quadrature(box, {0.0625, 4}, {held});
  EXPECT_NEAR(q.total_volume(), 4.9, 1e-12);
  EXPECT_GT(q.points.col(0).minCoeff(), 0.1);
  // first moment: centroid of the free part at x = 2.55
  const double cx = (q.points.col(0).array() * q.volumes.array()).sum() / q.total_volume();
  EXPECT_NEAR(cx, 2.55, 1e-12);
}

// partial volumes across x converge: a sphere region removed from a box
TEST(Quadrature, SphereCutConvergesUnderRefinement) {
  geometry::BoxSolid box({0, 0, 0}, {1, 1, 1});
  const auto sphere = geometry::Region::sphere({0.5, 0.5, 0.5}, 0.3);
  const double exact = 1.0 - 4.0 / 3.0 * M_PI * 0.027;
  auto error = [&](double h, int s) {
    return std::abs(quadrature::build_grid_quadrature(box, {h, s}, {sphere}).total_volume() - exact) / exact;
  };
  for (double h : {0.1, 0.05, 0.025}) EXPECT_LT(error(h, 4), 1e-4) << h;
  // one line per cell (midpoint rule across) is coarser than 4 x 4 sub-lines
  EXPECT_GT(error(0.1, 1), error(0.1, 4));
}

// a closed mesh's quadrature volume converges to its enclosed volume
TEST(Quadrature, ClosedMeshVolumeConverges) {
  const std::string path = std::string(FREEFORM_SOURCE_DIR) + "/data/meshes/spot.obj";
  auto solid = geometry::make_mesh_solid(geometry::read_triangle_mesh(path), path);
  const double exact = solid->enclosed_volume();
  EXPECT_NEAR(exact, 0.718259, 1e-5);  // stats.json of the shared data (trimesh)
  const double L = solid->bounds().longest_side();
  auto error = [&](double f) {
    return std::abs(quadrature::build_grid_quadrature(*solid, {L / f, 4}).total_volume() - exact) / exact;
  };
  EXPECT_LT(error(20), 2e-3);
  EXPECT_LT(error(40), 2e-4);
  EXPECT_LT(error(80), 1e-4);
}

TEST(Quadrature, AllSharedClosedMeshesBuildQuadrature) {
  const std::string dir = fft::shared_data("meshes");
  FF_REQUIRE_SHARED(dir);
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    auto solid = geometry::make_mesh_solid(geometry::read_triangle_mesh(entry.path().string()), entry.path().string());
    const double L = solid->bounds().longest_side();
    const auto q = quadrature::build_grid_quadrature(*solid, {L / 60, 4});
    EXPECT_NEAR(q.total_volume() / solid->enclosed_volume(), 1.0, 1e-2) << entry.path();
    ++count;
  }
  EXPECT_GE(count, 11);
}

TEST(Quadrature, OpenMeshIsRefused) {
  const std::string path = fft::shared_data("messy/elephant-with-holes.off");
  FF_REQUIRE_SHARED(path);
  try {
    geometry::make_mesh_solid(geometry::read_triangle_mesh(path), path);
    FAIL() << "expected freeform::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not closed"), std::string::npos) << e.what();
  }
}

TEST(Quadrature, StlSoupIsWelded) {
  const std::string path = fft::shared_data("meshes/plate_holes.stl");
  FF_REQUIRE_SHARED(path);
  const auto mesh = geometry::read_triangle_mesh(path);
  EXPECT_EQ(mesh.V.rows(), 618);  // 3756 corners welded (stats.json)
  EXPECT_EQ(geometry::count_open_edges(mesh), 0);
}
