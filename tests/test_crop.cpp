// Crops and floaters: a capture is a scene, and the user simulates one object of it. The test
// scene is a synthetic tile (a splat ball on a splat slab, two floater clusters, faint
// Gaussians near and far), built so that which Gaussian belongs to the ball is known by
// construction; the masks are checked against that and against analytic distances to a box.
#include "test_support.hpp"

#include <cmath>
#include <fstream>
#include <array>
#include <map>
#include <set>

#include "freeform/formats/ply_file.hpp"
#include "freeform/geometry/alpha_wrap.hpp"
#include "freeform/geometry/object_selection.hpp"
#include "freeform/io/build_config.hpp"
#include "freeform/io/skinning_file.hpp"
#include "freeform/io/surface_output.hpp"
#include "freeform/io/trajectory_file.hpp"
#include "freeform/scene/scene.hpp"

using namespace freeform;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Gaussians as a trained splat of a surface has them: flat (size, 0.7 size, size / 20) and
/// tangent to the normal, each with an opacity logit; colour of SH degree 1.
struct SplatSet {
  std::vector<Eigen::Vector3d> centres, normals;
  std::vector<double> sizes, logits;
  void add(const Eigen::Vector3d& c, const Eigen::Vector3d& n, double size, double logit) {
    centres.push_back(c);
    normals.push_back(n.normalized());
    sizes.push_back(size);
    logits.push_back(logit);
  }
  long size() const { return long(centres.size()); }
};

formats::PlyFile splat_ply(const SplatSet& g) {
  formats::PlyFile ply;
  ply.format = formats::PlyFormat::BinaryLittleEndian;
  formats::PlyElement v;
  v.name = "vertex";
  v.count = g.size();
  std::vector<std::string> names = {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2"};
  for (int k = 0; k < 9; ++k) names.push_back("f_rest_" + std::to_string(k));
  for (const char* s : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) names.push_back(s);
  for (const auto& name : names) v.properties.push_back({name, formats::PlyType::Float32});
  v.values.assign(names.size(), std::vector<double>(size_t(g.size()), 0.0));
  v.list_offsets.resize(names.size());
  v.list_items.resize(names.size());
  auto col = [&](const std::string& name) -> std::vector<double>& { return v.values[size_t(v.find(name))]; };
  for (long i = 0; i < g.size(); ++i) {
    const size_t r = size_t(i);
    const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), g.normals[r]);
    for (int d = 0; d < 3; ++d) col(std::string(1, "xyz"[d]))[r] = float(g.centres[r](d));
    col("f_dc_0")[r] = float(0.1 * double(i % 7));
    col("f_rest_1")[r] = float(0.05 * double(i % 3) - 0.05);
    col("opacity")[r] = float(g.logits[r]);
    col("scale_0")[r] = float(std::log(g.sizes[r]));
    col("scale_1")[r] = float(std::log(0.7 * g.sizes[r]));
    col("scale_2")[r] = float(std::log(g.sizes[r] / 20.0));
    col("rot_0")[r] = float(q.w());
    col("rot_1")[r] = float(q.x());
    col("rot_2")[r] = float(q.y());
    col("rot_3")[r] = float(q.z());
  }
  ply.elements.push_back(v);
  return ply;
}

/// The tile and what each of its Gaussians is.
struct Tile {
  SplatSet splats;
  std::vector<int> ball;          ///< the ball's Gaussians and the faint ones on its surface: the object
  std::set<int> floaters_in_crop; ///< in the crop box but far from the ball
  long outside_crop = 0;
  geometry::Region crop = geometry::Region::box({-0.45, -0.45, 0.2}, {0.45, 0.45, 1.1});
  static constexpr double radius = 0.25;
  const Eigen::Vector3d centre{0, 0, 0.5};
};

Tile make_tile() {
  Tile t;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  const long n = 1500;
  const double size = std::sqrt(4.0 * kPi / double(n)) * Tile::radius;  // about the spacing
  for (long i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (double(i) + 0.5) / double(n), r = std::sqrt(1.0 - z * z), a = golden * double(i);
    const Eigen::Vector3d u(r * std::cos(a), r * std::sin(a), z);
    t.ball.push_back(int(t.splats.size()));
    t.splats.add(t.centre + Tile::radius * u, u, size, 2.0);
  }
  // faint Gaussians on the ball's surface (haze a capture has): part of the object
  for (long i = 0; i < 20; ++i) {
    const Eigen::Vector3d u = Eigen::Vector3d(std::cos(0.9 * double(i)), std::sin(0.9 * double(i)), 0.3 * double(i % 5) - 0.6).normalized();
    t.ball.push_back(int(t.splats.size()));
    t.splats.add(t.centre + 1.02 * Tile::radius * u, u, size, -4.0);
  }
  // the slab under it, two layers of a 1.6 m square: outside the crop
  for (int layer = 0; layer < 2; ++layer)
    for (int ix = 0; ix <= 32; ++ix)
      for (int iy = 0; iy <= 32; ++iy, ++t.outside_crop)
        t.splats.add({-0.8 + 0.05 * ix, -0.8 + 0.05 * iy, 0.05 * layer}, {0, 0, layer ? 1.0 : -1.0}, 0.03, 3.0);
  // a floater cluster inside the crop box, 0.4 m from the ball, and one outside the crop
  for (const Eigen::Vector3d& at : {Eigen::Vector3d(0.35, 0.35, 0.95), Eigen::Vector3d(-0.6, 0.5, 1.3)})
    for (long i = 0; i < 12; ++i) {
      const Eigen::Vector3d d(std::cos(2.1 * double(i)), std::sin(2.1 * double(i)), 0.5 * double(i % 3) - 0.5);
      const bool in_crop = at.x() > 0;
      if (in_crop) t.floaters_in_crop.insert(int(t.splats.size()));
      else ++t.outside_crop;
      t.splats.add(at + 0.02 * d, d, 0.01, 1.5);
    }
  // faint Gaussians scattered in the crop box, at least 0.12 m off the ball: floaters too
  for (long i = 0; i < 30; ++i) {
    const Eigen::Vector3d p(0.4 * std::cos(1.3 * double(i)), 0.4 * std::sin(1.7 * double(i)), 0.22 + 0.85 * double(i) / 30.0);
    if ((p - t.centre).norm() < Tile::radius + 0.12) continue;
    t.floaters_in_crop.insert(int(t.splats.size()));
    t.splats.add(p, {0, 0, 1}, 0.01, -3.0);
  }
  return t;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

}  // namespace

TEST(Crop, MaskTakesTheUnionOfRegionsAndIndicesAndNamesBadOnes) {
  const Points p = fft::random_points(400, Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 3);
  const std::vector<geometry::Region> regions = {geometry::Region::sphere({0.2, 0.2, 0.2}, 0.2),
                                                 geometry::Region::half_space({1, 0, 0}, -0.5)};  // x <= -0.5: none
  const std::vector<long> indices = {3, 399};
  const std::vector<char> keep = geometry::crop_mask(p, regions, indices, "cloud.ply");
  for (long i = 0; i < p.rows(); ++i) {
    const bool expected = (p.row(i) - Eigen::RowVector3d(0.2, 0.2, 0.2)).norm() <= 0.2 || i == 3 || i == 399;
    EXPECT_EQ(bool(keep[size_t(i)]), expected) << i;
  }
  EXPECT_EQ(geometry::crop_mask(p, {}, {}, "cloud.ply"), std::vector<char>(400, 1));
  const std::string out_of_range = fft::error_of([&] { geometry::crop_mask(p, {}, {5, 400}, "cloud.ply"); });
  EXPECT_NE(out_of_range.find("crop.indices[1] = 400"), std::string::npos) << out_of_range;
  EXPECT_NE(out_of_range.find("has 400"), std::string::npos) << out_of_range;
  const std::string none = fft::error_of([&] { geometry::crop_mask(p, {regions[1]}, {}, "cloud.ply"); });
  EXPECT_NE(none.find("keeps no point"), std::string::npos) << none;
}

TEST(Crop, NearSolidMaskIsInsideOrWithinTheDistanceOfABox) {
  // the distance to a box is known in closed form (Region::distance)
  const Eigen::Vector3d lo(0, 0, 0), hi(1.0, 0.8, 0.6);  // deep enough for cells wholly inside
  geometry::TriangleMesh box;  // 8 corners, 12 outward triangles
  box.V.resize(8, 3);
  for (int c = 0; c < 8; ++c) box.V.row(c) << (c & 1 ? hi : lo).x(), (c & 2 ? hi : lo).y(), (c & 4 ? hi : lo).z();
  box.F.resize(12, 3);
  box.F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5;
  const Points p = fft::random_points(20000, Eigen::Vector3d(-0.4, -0.4, -0.4), Eigen::Vector3d(1.4, 1.2, 1.0), 11);
  const double d = 0.1;
  const std::vector<char> near = geometry::near_solid_mask(p, box, d);
  const geometry::Region exact = geometry::Region::box(lo, hi);
  long checked = 0;
  for (long i = 0; i < p.rows(); ++i) {
    const double to_box = exact.distance(p.row(i).transpose());
    if (std::abs(to_box - d) < 1e-9) continue;  // on the threshold: either answer is right
    EXPECT_EQ(bool(near[size_t(i)]), to_box < d) << "point " << i << " at " << to_box << " from the box";
    ++checked;
  }
  EXPECT_GT(checked, 19990);
  // the same, each point on its own (no cells: distance 0 takes the pointwise path)
  const std::vector<char> inside = geometry::near_solid_mask(p, box, 0.0);
  for (long i = 0; i < p.rows(); ++i) EXPECT_EQ(bool(inside[size_t(i)]), exact.signed_distance(p.row(i).transpose()) < 0) << i;
}

TEST(Crop, TileVolumeIsTheCroppedBallWithoutItsFloaters) {
  fft::TempDir dir;
  const Tile t = make_tile();
  formats::write_ply_file(dir.file("tile.ply"), splat_ply(t.splats));
  const auto g = geometry::read_input_geometry(dir.file("tile.ply"));
  geometry::VolumeSettings s;
  s.crop_regions = {t.crop};
  const geometry::RecoveredVolume v = geometry::recover_volume(g, s);
  EXPECT_EQ(v.object_points, t.ball);
  EXPECT_EQ(v.cropped_out, t.outside_crop);
  EXPECT_EQ(v.floaters, long(t.floaters_in_crop.size()));
  EXPECT_GE(v.dropped_components, 1);  // the cluster's own wrap
  const double ball = 4.0 / 3.0 * kPi * std::pow(Tile::radius, 3);
  EXPECT_LT(std::abs(v.volume / ball - 1.0), 0.06) << v.volume << " vs " << ball;
  // the same object by indices alone
  geometry::VolumeSettings by_index;
  by_index.crop_indices.assign(t.ball.begin(), t.ball.end());
  EXPECT_EQ(geometry::recover_volume(g, by_index).object_points, t.ball);
  // crops are for points: a mesh or a primitive with one is refused
  geometry::InputGeometry mesh;
  mesh.kind = geometry::InputKind::Mesh;
  mesh.path = "cube.obj";
  mesh.mesh = io::box_surface(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 2);  // any mesh: refused before it is read
  EXPECT_NE(fft::error_of([&] { geometry::recover_volume(mesh, s); }).find("is a mesh"), std::string::npos);
  modes::BuildSettings primitive;
  primitive.input = "box:1x1x1";
  primitive.volume.crop_indices = {0};
  EXPECT_NE(fft::error_of([&] { modes::build_modes(primitive); }).find("primitive"), std::string::npos);
}

TEST(Crop, CroppedObjectMovesInTheSceneAndTheRestIsWrittenUnchanged) {
  fft::TempDir dir;
  const Tile t = make_tile();
  formats::write_ply_file(dir.file("tile.ply"), splat_ply(t.splats));
  // the crop through the config file, as a user writes it
  write_text(dir.file("build.json"), R"({"input": "tile.ply", "modes": 6, "material": {"E": 1e5},
    "crop": {"regions": [{"type": "box", "min": [-0.45, -0.45, 0.2], "max": [0.45, 0.45, 1.1]}]},
    "boundary": {"held": [{"type": "half_space", "normal": [0, 0, 1], "offset": 0.3}]}})");
  const modes::BuildSettings b = io::read_build_config(dir.file("build.json"), {});
  ASSERT_EQ(b.volume.crop_regions.size(), 1u);
  const modes::ModeSet built = pipeline::build(b);
  EXPECT_EQ(built.object_points, t.ball);
  io::write_mode_file(built, dir.file("ball.h5"), "");
  const modes::ModeSet ms = io::read_mode_file(dir.file("ball.h5"));
  EXPECT_EQ(ms.object_points, t.ball);
  ASSERT_EQ(ms.settings.volume.crop_regions.size(), 1u);  // the record keeps the crop
  EXPECT_EQ(ms.settings.volume.crop_regions[0].b, t.crop.b);

  write_text(dir.file("scene.json"), R"({"integrator": "implicit_euler", "frames": 3, "gravity": [0, 0, -9.81],
    "objects": [{"modes": "ball.h5", "boundary": [{"type": "held",
       "region": {"type": "half_space", "normal": [0, 0, 1], "offset": 0.3}}]}],
    "output": {"mesh_format": "none", "vtu": false, "png_frames": [-1], "skinning": true,
               "splat_camera": {"position": [2, 1, 1], "target": [0, 0, 0.4], "up": [0, 0, 1], "size": [48, 32]}}})");
  const scene::RunSummary r = scene::run_scene(scene::read_scene(dir.file("scene.json")), dir.file("out"));
  EXPECT_EQ(r.not_converged, 0);
  EXPECT_TRUE(std::filesystem::exists(dir.file("out/object_splats_3.png")));
  const formats::PlyFile in = formats::read_ply_file(dir.file("tile.ply"));
  const formats::PlyFile out = formats::read_ply_file(dir.file("out/splats/object_00003.ply"));
  const formats::PlyElement &a = *in.find("vertex"), &d = *out.find("vertex");
  ASSERT_EQ(a.count, d.count);
  const std::set<int> object(t.ball.begin(), t.ball.end());
  long unchanged = 0;
  for (long i = 0; i < a.count; ++i) {
    if (object.count(int(i))) continue;
    for (size_t p = 0; p < a.properties.size(); ++p)
      ASSERT_EQ(d.values[p][size_t(i)], a.values[p][size_t(i)]) << a.properties[p].name << " of Gaussian " << i;
    ++unchanged;
  }
  EXPECT_EQ(unchanged, a.count - long(t.ball.size()));
  // the ball sagged: its top came down
  const int top = t.ball[0];  // the Fibonacci lattice starts at the pole
  const int z = a.find("z");
  EXPECT_LT(d.values[size_t(z)][size_t(top)], a.values[size_t(z)][size_t(top)] - 1e-5);

  // the compact output and the trajectory's last state give the frame's file: positions by
  // x = X + sum_j W_j Z_j [X; 1], the covariance through F (float32 weights, float32 file)
  const io::SkinningFile f = io::read_skinning_file(dir.file("out/object_skinning.h5"));
  EXPECT_EQ(f.input_index, t.ball);
  EXPECT_TRUE(f.object_to_world.isIdentity());
  const io::Trajectory traj = io::read_trajectory(dir.file("out/trajectory.h5"));
  const long n = f.weights.W.cols();
  ASSERT_EQ(traj.z.cols(), 12 * n);
  const Eigen::RowVectorXd zl = traj.z.bottomRows(1);
  auto Zj = [&](long j) {
    Eigen::Matrix<double, 3, 4> M;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) M(r, c) = zl(12 * j + 4 * r + c);
    return M;
  };
  const geometry::GaussianSplats input = geometry::read_splats(dir.file("tile.ply"));
  const geometry::GaussianSplats written = geometry::read_splats(dir.file("out/splats/object_00003.ply"));
  double worst_x = 0, worst_sigma = 0;
  for (long k = 0; k < f.rest.rows(); ++k) {
    const Eigen::Vector3d X = f.rest.row(k).transpose();
    const Eigen::Vector4d Xh(X.x(), X.y(), X.z(), 1.0);
    Eigen::Vector3d x = X;
    Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
    for (long j = 0; j < n; ++j) {
      x += f.weights.W(k, j) * Zj(j) * Xh;
      F += f.weights.W(k, j) * Zj(j).leftCols<3>() + Zj(j) * Xh * f.weights.gradient.block<1, 3>(k, 3 * j);
    }
    const long i = f.input_index[size_t(k)];
    worst_x = std::max(worst_x, (x - written.centres.row(i).transpose()).norm());
    const Eigen::Matrix3d expected = F * geometry::splat_covariance(input, i) * F.transpose();
    worst_sigma = std::max(worst_sigma, (expected - geometry::splat_covariance(written, i)).norm() / expected.norm());
  }
  EXPECT_LT(worst_x, 2e-6) << "m";
  EXPECT_LT(worst_sigma, 1e-4);
}

TEST(Crop, ConfigErrorsNameTheField) {
  const std::string bad_index = fft::error_of([] { io::parse_build_config(R"({"crop": {"indices": [1, -2]}})", {}, "b.json"); });
  EXPECT_NE(bad_index.find("crop.indices[1]"), std::string::npos) << bad_index;
  const std::string not_list = fft::error_of([] { io::parse_build_config(R"({"crop": {"regions": 3}})", {}, "b.json"); });
  EXPECT_NE(not_list.find("crop.regions"), std::string::npos) << not_list;
  const std::string bad_distance = fft::error_of([] {
    geometry::VolumeSettings s;
    s.floater_distance = -1;
    geometry::validate(s);
  });
  EXPECT_NE(bad_distance.find("volume.floater_distance"), std::string::npos) << bad_distance;
}

TEST(PointCells, ThinningKeepsTheFirstPointOfEachCube) {
  // against a brute-force grouping: every cube's lowest index is kept, and nothing else
  const Points p = fft::random_points(5000, Eigen::Vector3d(-1, 0, 2), Eigen::Vector3d(1, 0.5, 2.3), 5);
  const double cell = 0.07;
  const std::vector<long> kept = geometry::one_point_per_cell(p, cell);
  std::map<std::array<long, 3>, long> first;
  const Eigen::RowVector3d lo = p.colwise().minCoeff();
  for (long i = 0; i < p.rows(); ++i) {
    const Eigen::RowVector3d c = ((p.row(i) - lo) / cell).array().floor();
    first.emplace(std::array<long, 3>{long(c(0)), long(c(1)), long(c(2))}, i);  // keeps the first
  }
  std::vector<long> expected;
  for (const auto& [cube, i] : first) expected.push_back(i);
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(kept, expected);
  EXPECT_LT(kept.size(), 5000u);
  EXPECT_EQ(geometry::one_point_per_cell(p, 0).size(), 5000u);
}

TEST(Captures, ChunkedWeightsAreTheOnesOfEachPoint) {
  // a capture's points go through the basis in chunks of 2^16: the numbers of point sets
  // below the chunk size, each in its row, to the bit
  modes::BuildSettings b;
  b.input = "box:2x1x1";
  b.modes = 6;
  b.fit_cubature = false;
  const modes::ModeSet ms = modes::build_modes(b);
  const Points p = fft::random_points(70000, Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(3, 2, 2), 9);
  std::vector<char> uncovered;
  const modes::HandleWeights whole = ms.basis.evaluate(p, -1, true, &uncovered);
  const long half = 35000;
  std::vector<char> u1, u2;
  const modes::HandleWeights a = ms.basis.evaluate(p.topRows(half), -1, true, &u1);
  const modes::HandleWeights c = ms.basis.evaluate(p.bottomRows(p.rows() - half), -1, true, &u2);
  EXPECT_EQ(whole.W.topRows(half), a.W);
  EXPECT_EQ(whole.W.bottomRows(p.rows() - half), c.W);
  // the gradients too, also where no kernel reaches (zero there: they were left uninitialised)
  EXPECT_EQ(whole.gradient.topRows(half), a.gradient);
  EXPECT_EQ(whole.gradient.bottomRows(p.rows() - half), c.gradient);
  u1.insert(u1.end(), u2.begin(), u2.end());
  EXPECT_EQ(uncovered, u1);
  EXPECT_GT(std::count(uncovered.begin(), uncovered.end(), char(1)), 0);  // some lie beyond the kernels
}
