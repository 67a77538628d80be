// Any geometry in: PLY of every encoding, XYZ, 3DGS splats, messy meshes and point
// clouds become closed volumes; deformed splats keep their layout; bad files are refused with a
// message that says what and where. Volumes are compared with analytic ones (spheres) or with
// the closed original's.
#include "test_support.hpp"

#include <cmath>
#include <fstream>
#include <random>

#include "freeform/geometry/alpha_wrap.hpp"
#include "freeform/formats/ply_file.hpp"
#include "freeform/scene/scene.hpp"

using namespace freeform;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// n points spread evenly on a sphere (Fibonacci lattice), with outward normals.
Points sphere_points(long n, double radius, Points* normals = nullptr) {
  Points p(n, 3);
  if (normals) normals->resize(n, 3);
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (long i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (double(i) + 0.5) / double(n), r = std::sqrt(1.0 - z * z), t = golden * double(i);
    const Eigen::RowVector3d u(r * std::cos(t), r * std::sin(t), z);
    p.row(i) = radius * u;
    if (normals) normals->row(i) = u;
  }
  return p;
}

formats::PlyFile point_ply(const Points& p, formats::PlyFormat format, formats::PlyType type) {
  formats::PlyFile ply;
  ply.format = format;
  ply.header_lines = {"comment written by the FreeForm tests"};
  formats::PlyElement v;
  v.name = "vertex";
  v.count = p.rows();
  for (const char* n : {"x", "y", "z"}) v.properties.push_back({n, type});
  v.properties.push_back({"red", formats::PlyType::UInt8});
  v.values.resize(4);
  v.list_offsets.resize(4);
  v.list_items.resize(4);
  for (long r = 0; r < p.rows(); ++r) {
    for (int d = 0; d < 3; ++d) v.values[size_t(d)].push_back(p(r, d));
    v.values[3].push_back(double(r % 256));
  }
  ply.elements.push_back(v);
  return ply;
}

/// Flat Gaussians tangent to a sphere (as a trained splat of a ball has): scale
/// (s, s, s/20) in log form, rotation taking z to the normal, opacity logit 2.
formats::PlyFile sphere_splats(long n, double radius, bool with_rest) {
  Points normals;
  const Points c = sphere_points(n, radius, &normals);
  formats::PlyFile ply;
  ply.format = formats::PlyFormat::BinaryLittleEndian;
  formats::PlyElement v;
  v.name = "vertex";
  v.count = n;
  std::vector<std::string> names = {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"};
  if (with_rest)
    for (int k = 0; k < 9; ++k) names.push_back("f_rest_" + std::to_string(k));
  for (const char* s : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) names.push_back(s);
  for (const auto& name : names) v.properties.push_back({name, formats::PlyType::Float32});
  v.values.assign(names.size(), std::vector<double>(size_t(n), 0.0));
  v.list_offsets.resize(names.size());
  v.list_items.resize(names.size());
  auto col = [&](const std::string& name) -> std::vector<double>& { return v.values[size_t(v.find(name))]; };
  const double s = 2.0 * radius * std::sqrt(4.0 * kPi / double(n)) / 2.0;  // about the point spacing
  for (long i = 0; i < n; ++i) {
    const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), normals.row(i).transpose());
    const double vals[] = {c(i, 0), c(i, 1), c(i, 2)};
    for (int d = 0; d < 3; ++d) col(std::string(1, "xyz"[d]))[size_t(i)] = float(vals[d]);
    col("f_dc_0")[size_t(i)] = float(0.1 * double(i % 7));
    if (with_rest) col("f_rest_4")[size_t(i)] = float(-0.01 * double(i % 5));
    col("opacity")[size_t(i)] = 2.0f;
    col("scale_0")[size_t(i)] = float(std::log(s));
    col("scale_1")[size_t(i)] = float(std::log(0.7 * s));
    col("scale_2")[size_t(i)] = float(std::log(s / 20.0));
    col("rot_0")[size_t(i)] = float(q.w());
    col("rot_1")[size_t(i)] = float(q.x());
    col("rot_2")[size_t(i)] = float(q.y());
    col("rot_3")[size_t(i)] = float(q.z());
  }
  ply.elements.push_back(v);
  return ply;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

}  // namespace

TEST(PlyFile, EveryEncodingAndTypeRoundTrips) {
  fft::TempDir dir;
  const Points p = fft::random_points(50, {-1, -2, -3}, {1, 2, 3});
  for (auto format : {formats::PlyFormat::Ascii, formats::PlyFormat::BinaryLittleEndian, formats::PlyFormat::BinaryBigEndian})
    for (auto type : {formats::PlyType::Float32, formats::PlyType::Float64}) {
      const std::string file = dir.file("p.ply");
      formats::write_ply_file(file, point_ply(p, format, type));
      const geometry::PointCloud c = geometry::read_point_cloud(file);
      ASSERT_EQ(c.positions.rows(), p.rows());
      const double tol = type == formats::PlyType::Float32 ? 1e-6 : 1e-15;
      EXPECT_LT((c.positions - p).cwiseAbs().maxCoeff(), tol * 4) << int(format) << " " << int(type);
      EXPECT_EQ(c.layout.elements[0].values[3][17], 17.0);  // the uchar column survives
      EXPECT_EQ(c.layout.header_lines.size(), 1u);
      // written back in its own layout: the same bytes
      formats::write_ply_file(dir.file("q.ply"), c.layout);
      std::ifstream a(file, std::ios::binary), b(dir.file("q.ply"), std::ios::binary);
      const std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
      EXPECT_EQ(sa, sb) << int(format) << " " << int(type);
    }
}

TEST(PlyFile, ListsAndOtherElementsAreSkippedAndKept) {
  fft::TempDir dir;
  // a mesh PLY with an ASCII face list: the reader keeps it, the classifier calls it a mesh
  write_text(dir.file("tet.ply"),
             "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
             "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
             "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  const formats::PlyFile ply = formats::read_ply_file(dir.file("tet.ply"));
  ASSERT_NE(ply.find("face"), nullptr);
  EXPECT_EQ(ply.find("face")->list_offsets[0].back(), 12);
  EXPECT_EQ(geometry::classify_input(dir.file("tet.ply")), geometry::InputKind::Mesh);
  const auto g = geometry::read_input_geometry(dir.file("tet.ply"), 2.0);
  EXPECT_NEAR(std::abs(geometry::signed_volume(g.mesh)), 8.0 / 6.0, 1e-12);  // scaled by 2
}

TEST(PointCloud, XyzWithAndWithoutNormals) {
  fft::TempDir dir;
  write_text(dir.file("a.xyz"), "# three columns\n0 0 0\n1 0 0\n\n0 1 0\n0 0 1\n");
  write_text(dir.file("b.xyz"), "0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n0 0 1 0 0 1\n");
  const auto a = geometry::read_point_cloud(dir.file("a.xyz"));
  const auto b = geometry::read_point_cloud(dir.file("b.xyz"));
  EXPECT_EQ(a.positions.rows(), 4);
  EXPECT_EQ(a.normals.rows(), 0);
  EXPECT_EQ(b.normals.rows(), 4);
  EXPECT_EQ(b.positions(1, 0), 1.0);
  EXPECT_EQ(geometry::classify_input(dir.file("a.xyz")), geometry::InputKind::PointCloud);
}

TEST(PointCloud, SharedFilesReadInBothEncodings) {
  const std::string kitten = fft::shared_data("pointclouds/kitten.xyz");
  const std::string noodle = fft::shared_data("pointclouds/cupnoodle_colmap_sparse.ply");
  FF_REQUIRE_SHARED(kitten);
  EXPECT_EQ(geometry::read_point_cloud(kitten).positions.rows(), 5210);
  const auto c = geometry::read_point_cloud(noodle);
  EXPECT_EQ(c.positions.rows(), 22341);
  EXPECT_EQ(c.layout.find("vertex")->properties[6].type, formats::PlyType::UInt8);  // red
  EXPECT_EQ(geometry::classify_input(noodle), geometry::InputKind::PointCloud);
}

TEST(Volume, ClosedMeshIsItsOwnVolumeAndTheWrapIsClose) {
  const std::string spot = std::string(FREEFORM_SOURCE_DIR) + "/data/meshes/spot.obj";
  const auto g = geometry::read_input_geometry(spot);
  const geometry::RecoveredVolume own = geometry::recover_volume(g, {});
  EXPECT_EQ(own.method, geometry::VolumeMethod::Mesh);
  EXPECT_NEAR(own.volume, 0.718259, 1e-5);  // stats.json of the shared data
  geometry::VolumeSettings wrap;
  wrap.method = geometry::VolumeMethod::AlphaWrap;
  const geometry::RecoveredVolume w = geometry::recover_volume(g, wrap);
  EXPECT_EQ(w.method, geometry::VolumeMethod::AlphaWrap);
  EXPECT_EQ(geometry::count_open_edges(w.boundary), 0);
  // the wrap lies outside the surface by about the offset: volume grows by ~ area x offset
  EXPECT_GT(w.volume, own.volume);
  EXPECT_LT(std::abs(w.volume / own.volume - 1.0), 0.03);
}

TEST(Volume, MeshWithHolesRecoversTheClosedOriginal) {
  const std::string spot = std::string(FREEFORM_SOURCE_DIR) + "/data/meshes/spot.obj";
  geometry::InputGeometry g = geometry::read_input_geometry(spot);
  const double closed = std::abs(geometry::signed_volume(g.mesh));
  // cut 12 holes: all triangles within 0.04 m of 12 surface vertices, plus duplicate a part
  const std::vector<long> centres = {0, 200, 400, 800, 1100, 1500, 1700, 2000, 2300, 2500, 2700, 2900};
  std::vector<int> keep;
  for (long f = 0; f < g.mesh.F.rows(); ++f) {
    bool cut = false;
    for (long c : centres)
      if ((g.mesh.V.row(g.mesh.F(f, 0)) - g.mesh.V.row(c)).norm() < 0.04) cut = true;
    if (!cut) keep.push_back(int(f));
  }
  geometry::TriangleMesh holed;
  holed.V = g.mesh.V;
  holed.F.resize(long(keep.size()), 3);
  for (size_t k = 0; k < keep.size(); ++k) holed.F.row(long(k)) = g.mesh.F.row(keep[k]);
  ASSERT_GT(geometry::count_open_edges(holed), 50);
  g.mesh = holed;
  // "mesh" refuses an open mesh and names the option; auto wraps it
  geometry::VolumeSettings as_mesh;
  as_mesh.method = geometry::VolumeMethod::Mesh;
  EXPECT_NE(fft::error_of([&] { geometry::recover_volume(g, as_mesh); }).find("volume.method"), std::string::npos);
  const geometry::RecoveredVolume w = geometry::recover_volume(g, {});
  EXPECT_EQ(w.method, geometry::VolumeMethod::AlphaWrap);
  EXPECT_EQ(geometry::count_open_edges(w.boundary), 0);
  EXPECT_LT(std::abs(w.volume / closed - 1.0), 0.04) << w.volume << " vs " << closed;
}

TEST(Volume, PointCloudOfASphere) {
  const double R = 0.5;
  geometry::InputGeometry g;
  g.kind = geometry::InputKind::PointCloud;
  g.path = "sphere";
  g.cloud.positions = sphere_points(4000, R);
  const geometry::RecoveredVolume w = geometry::recover_volume(g, {});
  const double exact = 4.0 / 3.0 * kPi * R * R * R;
  EXPECT_LT(std::abs(w.volume / exact - 1.0), 0.04) << w.volume << " vs " << exact;
}

TEST(Volume, SparseCloudIsRefusedWithAHint) {
  geometry::InputGeometry g;
  g.kind = geometry::InputKind::PointCloud;
  g.path = "sparse";
  g.cloud.positions = fft::random_points(12, {0, 0, 0}, {1, 1, 1});
  geometry::VolumeSettings s;
  s.alpha = 0.02;  // fixed and far below the spacing: a hollow result is an error, not a volume
  const std::string msg = fft::error_of([&] { geometry::recover_volume(g, s); });
  EXPECT_NE(msg.find("too sparse"), std::string::npos) << msg;
  EXPECT_NE(msg.find("volume.alpha"), std::string::npos) << msg;
}

TEST(Splats, RoundTripByIdentityReproducesTheFile) {
  fft::TempDir dir;
  for (bool rest : {false, true}) {
    const std::string file = dir.file(rest ? "full.ply" : "reduced.ply");
    formats::write_ply_file(file, sphere_splats(500, 0.3, rest));
    ASSERT_EQ(geometry::classify_input(file), geometry::InputKind::Splats);
    const geometry::GaussianSplats s = geometry::read_splats(file);
    Eigen::MatrixX3d F(3 * s.size(), 3);
    for (long i = 0; i < s.size(); ++i) F.middleRows<3>(3 * i).setIdentity();
    const formats::PlyFile out = geometry::deformed_splats(s, s.centres, F);
    const formats::PlyElement& a = *s.layout.find("vertex");
    const formats::PlyElement& b = *out.find("vertex");
    ASSERT_EQ(a.properties.size(), b.properties.size());
    for (size_t p = 0; p < a.properties.size(); ++p) {
      EXPECT_EQ(a.properties[p].name, b.properties[p].name);
      EXPECT_EQ(a.properties[p].type, b.properties[p].type);
      for (long r = 0; r < a.count; ++r) {
        const double x = a.values[p][size_t(r)], y = b.values[p][size_t(r)];
        // stored as float32: equal to float rounding (the quaternions were unit already)
        EXPECT_NEAR(float(y), float(x), 2e-6 * std::max(1.0, std::abs(x))) << a.properties[p].name << " row " << r;
      }
    }
  }
}

TEST(Splats, CovarianceMapsAsFSigmaFt) {
  fft::TempDir dir;
  formats::write_ply_file(dir.file("s.ply"), sphere_splats(64, 0.3, false));
  const geometry::GaussianSplats s = geometry::read_splats(dir.file("s.ply"));
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Matrix3d stretch = Eigen::Vector3d(2.0, 0.5, 1.5).asDiagonal();
  for (const Eigen::Matrix3d& Fi : {Eigen::Matrix3d(2.0 * Eigen::Matrix3d::Identity()), Q, Eigen::Matrix3d(Q * stretch)}) {
    Eigen::MatrixX3d F(3 * s.size(), 3);
    for (long i = 0; i < s.size(); ++i) F.middleRows<3>(3 * i) = Fi;
    const formats::PlyFile out = geometry::deformed_splats(s, s.centres, F);
    const std::string file = dir.file("out.ply");
    formats::write_ply_file(file, out);
    const geometry::GaussianSplats d = geometry::read_splats(file);
    for (long i = 0; i < s.size(); ++i) {
      const Eigen::Matrix3d want = Fi * geometry::splat_covariance(s, i) * Fi.transpose();
      const Eigen::Matrix3d got = geometry::splat_covariance(d, i);
      EXPECT_LT((got - want).norm(), 1e-5 * want.norm()) << i;
    }
    if (Fi.isApprox(2.0 * Eigen::Matrix3d::Identity())) {
      // uniform stretch: scales double, rotations unchanged
      EXPECT_LT((d.scales - 2.0 * s.scales).cwiseAbs().maxCoeff(), 1e-6 * s.scales.maxCoeff());
      EXPECT_LT((d.rotations - s.rotations).cwiseAbs().maxCoeff(), 1e-6);
    }
    if (Fi.isApprox(Q)) {
      // pure rotation: q' = q_Q q, scales unchanged
      const Eigen::Quaterniond qQ(Q);
      for (long i = 0; i < s.size(); ++i) {
        const Eigen::Quaterniond q0(s.rotations(i, 0), s.rotations(i, 1), s.rotations(i, 2), s.rotations(i, 3));
        const Eigen::Quaterniond want = qQ * q0;
        const Eigen::Quaterniond got(d.rotations(i, 0), d.rotations(i, 1), d.rotations(i, 2), d.rotations(i, 3));
        EXPECT_GT(std::abs(want.dot(got)), 1 - 1e-6) << i;
      }
      EXPECT_LT((d.scales - s.scales).cwiseAbs().maxCoeff(), 1e-6 * s.scales.maxCoeff());
    }
  }
}

TEST(Volume, SplatsOfABallFillTheBall) {
  fft::TempDir dir;
  const double R = 0.3;
  formats::write_ply_file(dir.file("ball.ply"), sphere_splats(3000, R, false));
  const auto g = geometry::read_input_geometry(dir.file("ball.ply"));
  const geometry::RecoveredVolume w = geometry::recover_volume(g, {});
  const double exact = 4.0 / 3.0 * kPi * R * R * R;
  // a solid ball, not a shell of centres; slightly larger by the ellipsoids' thickness and offset
  EXPECT_LT(std::abs(w.volume / exact - 1.0), 0.05) << w.volume << " vs " << exact;
  // every splat fainter than the threshold: a clear error
  geometry::VolumeSettings faint;
  faint.splat_min_opacity = 0.99;
  EXPECT_NE(fft::error_of([&] { geometry::recover_volume(g, faint); }).find("splat_min_opacity"), std::string::npos);
}

TEST(Splats, SharedFilesOfBothLayoutsRead) {
  const std::string donut = fft::shared_data("splats/donut_mipsplatting.ply");
  const std::string udon = fft::shared_data("splats/udon_crop_3dgs.ply");
  FF_REQUIRE_SHARED(donut);
  const auto d = geometry::read_splats(donut);
  const auto u = geometry::read_splats(udon);
  EXPECT_EQ(d.size(), 45624);
  EXPECT_EQ(u.size(), 2153);
  EXPECT_EQ(u.layout.find("vertex")->properties.size(), 62u);
  EXPECT_LT((u.rotations.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-12);  // normalised on reading
}

TEST(BadInput, EveryKindIsAClearError) {
  fft::TempDir dir;
  struct Case {
    std::string name, text, expect;
  };
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n";
  const std::vector<Case> cases = {
      {"empty.ply", "", "is empty"},
      {"notply.ply", "hello\n", "not a PLY file"},
      {"noend.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "end_header"},
      {"badtype.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float16 x\nend_header\n1\n", "header line 4"},
      {"early.ply", "ply\nformat ascii 1.0\nproperty float x\nend_header\n", "before any element"},
      {"format.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown format"},
      {"short.ply", head + "end_header\n0 0 0\n1 1\n", "truncated"},
      {"huge.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nend_header\n",
       "room for fewer"},
      {"word.ply", head + "end_header\n0 0 0\n1 one 1\n", "not a number"},
      {"nan.ply", head + "end_header\n0 0 0\n1 nan 1\n", "vertex 1 has a NaN"},
      {"noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float q\nend_header\n1\n", "no scalar property 'x'"},
      {"nan.xyz", "0 0 0\n1 inf 0\n", "line 2 has a NaN or Inf"},
      {"cols.xyz", "0 0 0\n1 0\n", "line 2 has 2 columns"},
      {"empty.xyz", "# nothing\n", "no points"},
      {"zeroquat.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
       "property float opacity\nproperty float scale_0\nproperty float scale_1\nproperty float scale_2\n"
       "property float rot_0\nproperty float rot_1\nproperty float rot_2\nproperty float rot_3\nend_header\n"
       "0 0 0 1 -3 -3 -3 0 0 0 0\n",
       "Gaussian 0 has a zero"},
  };
  for (const auto& c : cases) {
    write_text(dir.file(c.name), c.text);
    const std::string msg = fft::error_of([&] { geometry::read_input_geometry(dir.file(c.name)); });
    EXPECT_NE(msg.find(c.expect), std::string::npos) << c.name << ": '" << msg << "'";
    EXPECT_NE(msg.find(c.name), std::string::npos) << c.name << " (the message names the file): '" << msg << "'";
  }
  // a truncated binary file (the real splat cut in half)
  const std::string donut = fft::shared_data("splats/donut_mipsplatting.ply");
  if (std::filesystem::exists(donut)) {
    std::ifstream in(donut, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    write_text(dir.file("half.ply"), bytes.substr(0, bytes.size() / 2));
    EXPECT_NE(fft::error_of([&] { geometry::read_splats(dir.file("half.ply")); }).find("truncated"), std::string::npos);
  }
}

TEST(Inputs, SplatObjectBuildsSimulatesAndWritesItsLayout) {
  // a splat ball held at its bottom under gravity, through the library: build -> scene -> files
  fft::TempDir dir;
  formats::write_ply_file(dir.file("ball.ply"), sphere_splats(2000, 0.3, true));
  modes::BuildSettings b;
  b.input = dir.file("ball.ply");
  b.modes = 6;
  b.material.youngs = 1e5;
  b.held_regions = {geometry::Region::half_space({0, 0, 1}, -0.25)};
  const modes::ModeSet ms = modes::build_modes(b);
  EXPECT_EQ(ms.input_kind, geometry::InputKind::Splats);
  EXPECT_EQ(ms.volume_method, "alpha_wrap");
  EXPECT_GT(ms.volume_boundary.F.rows(), 100);
  io::write_mode_file(ms, dir.file("ball.h5"), "");
  EXPECT_EQ(io::read_mode_file(dir.file("ball.h5")).volume_boundary.F.rows(), ms.volume_boundary.F.rows());
  write_text(dir.file("scene.json"), R"({"integrator": "implicit_euler", "frames": 3, "gravity": [0, 0, -9.81],
    "objects": [{"modes": "ball.h5", "boundary": [{"type": "held",
       "region": {"type": "half_space", "normal": [0, 0, 1], "offset": -0.25}}]}],
    "output": {"mesh_format": "none", "vtu": false, "png_frames": [-1],
               "splat_camera": {"position": [2, 1, 0.5], "target": [0, 0, 0], "up": [0, 0, 1], "size": [64, 48]}}})");
  const scene::RunSummary r = scene::run_scene(scene::read_scene(dir.file("scene.json")), dir.file("out"));
  EXPECT_EQ(r.not_converged, 0);
  // the last frame drawn as splats by the scene's camera: a PNG of its size
  {
    std::ifstream png(dir.file("out/object_splats_3.png"), std::ios::binary);
    ASSERT_TRUE(png.good());
    unsigned char head[24];
    png.read(reinterpret_cast<char*>(head), 24);
    const auto be32 = [&](int at) { return (long(head[at]) << 24) | (long(head[at + 1]) << 16) | (long(head[at + 2]) << 8) | long(head[at + 3]); };
    EXPECT_EQ(be32(16), 64);  // IHDR width
    EXPECT_EQ(be32(20), 48);  // IHDR height
  }
  const std::string last = dir.file("out/splats/object_00003.ply");
  ASSERT_TRUE(std::filesystem::exists(last));
  const formats::PlyFile in = formats::read_ply_header(dir.file("ball.ply")), out = formats::read_ply_file(last);
  ASSERT_EQ(out.find("vertex")->properties.size(), in.find("vertex")->properties.size());
  const geometry::GaussianSplats d = geometry::read_splats(last), s0 = geometry::read_splats(dir.file("ball.ply"));
  EXPECT_TRUE(d.centres.allFinite() && d.scales.allFinite());
  // it sagged: the top moved down, the held bottom did not move
  long top = 0, bottom = 0;
  s0.centres.col(2).maxCoeff(&top);
  s0.centres.col(2).minCoeff(&bottom);
  EXPECT_LT(d.centres(top, 2), s0.centres(top, 2) - 1e-5);
  EXPECT_NEAR(d.centres(bottom, 2), s0.centres(bottom, 2), 1e-6);
}

TEST(Inputs, SpuriousZeroModesAreFoundAndRefinedAway) {
  // The armadillo scaled to 1 m and held at its low-x 10%: at the default quadrature spacing
  // (h_k / 4) a node whose support grazes a few quadrature points gave an eigenmode with zero
  // energy (lambda_0 ~ -1e-15 of the spectrum's top) that sagged by metres under gravity.
  // Such nodes are now dropped (Rayleigh length below h_q / pi), so the default build needs no
  // refinement; with the dropping switched off the build must still see the mode and halve an
  // automatic spacing, and warn naming the option when the user fixed the spacing.
  const std::string armadillo = fft::shared_data("meshes/armadillo.off");
  FF_REQUIRE_SHARED(armadillo);
  modes::BuildSettings b;
  b.input = armadillo;
  b.input_scale = 1.0 / 151.3094;
  b.modes = 16;
  // the kernel spacing of the earlier default ((bounding-box volume / 320)^(1/3)), at which
  // this case has its spurious mode; the enclosed-volume default no longer meets it here
  b.kernel_spacing = 0.126;
  b.held_regions = {geometry::Region::half_space({1, 0, 0}, -0.33572666594126493)};
  const modes::ModeSet dropped = modes::build_modes(b);
  EXPECT_GT(dropped.underresolved_kernels, 0);
  EXPECT_EQ(dropped.spurious_modes, 0);
  EXPECT_NEAR(dropped.settings.quad_spacing, dropped.settings.kernel_spacing / 4, 1e-12);  // not refined
  // the build re-evaluates the basis only where a dropped node reached; the weights it stores
  // equal the stored kernels' basis evaluated afresh at every quadrature point
  const RowMatrixX fresh = dropped.basis.evaluate(dropped.quadrature.points, -1, false).W;
  EXPECT_LT((fresh - dropped.weights).cwiseAbs().maxCoeff(), 1e-12 * dropped.weights.cwiseAbs().maxCoeff());
  b.drop_underresolved_kernels = false;
  const modes::ModeSet automatic = modes::build_modes(b);
  EXPECT_EQ(automatic.underresolved_kernels, 0);
  EXPECT_EQ(automatic.spurious_modes, 0);
  EXPECT_LT(automatic.settings.quad_spacing, automatic.settings.kernel_spacing / 4 * 0.99);
  EXPECT_GT(automatic.eigen.eigenvalues(0), 1e3);  // no zero mode left
  // the lowest modes without refinement are the refined build's (an independent quadrature)
  for (int j : {0, 1, 15})
    EXPECT_NEAR(dropped.eigen.eigenvalues(j), automatic.eigen.eigenvalues(j), 0.03 * automatic.eigen.eigenvalues(j)) << j;
  b.quad_spacing = automatic.settings.kernel_spacing / 4;
  const modes::ModeSet fixed = modes::build_modes(b);
  EXPECT_EQ(fixed.spurious_modes, 1);
  ASSERT_FALSE(fixed.warnings.empty());
  EXPECT_NE(fixed.warnings.back().find("quadrature.spacing"), std::string::npos);
}

TEST(FuzzFindings, EachIsNowAClearError) {
  // inputs libFuzzer found crashing FreeForm (tests/fuzz/regressions, docs/robustness.md): a
  // number overflowing a double in scene and config JSON (nlohmann's out_of_range escaped),
  // a mode file whose dataset declares 2^45 bytes (allocated before reading), and an OFF file
  // with a truncated face list (an assertion inside assimp's triangulation)
  const std::string dir = std::string(FREEFORM_SOURCE_DIR) + "/tests/fuzz/regressions/";
  auto text = [&](const std::string& name) {
    std::ifstream in(dir + name, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  EXPECT_NE(fft::error_of([&] { scene::parse_scene(text("fuzz_scene-1"), "/tmp", "s.json"); }), "");
  EXPECT_NE(fft::error_of([&] { io::parse_build_config(text("fuzz_build_config-1"), {}, "c.json"); }), "");
  fft::TempDir tmp;
  std::filesystem::copy_file(dir + "fuzz_mode_file-1", tmp.file("m.h5"));
  EXPECT_NE(fft::error_of([&] { io::read_mode_file(tmp.file("m.h5")); }).find("corrupted"), std::string::npos);
  std::filesystem::copy_file(dir + "fuzz_mesh-1", tmp.file("t.off"));
  EXPECT_NE(fft::error_of([&] { geometry::read_triangle_mesh(tmp.file("t.off")); }), "");
  // a mode file whose corrupted object header makes libhdf5 itself ask malloc for 6e18 bytes:
  // the allocation fails inside HDF5 (an ASan abort only in the fuzzing build, which does not
  // let malloc return null), HDF5 reports an error, and the reader refuses the file
  std::filesystem::copy_file(dir + "fuzz_mode_file-2", tmp.file("m2.h5"));
  EXPECT_NE(fft::error_of([&] { io::read_mode_file(tmp.file("m2.h5")); }), "");
  // a mode file whose damaged object header made libhdf5 read freed memory (heap-use-after-free
  // in H5O__msg_iterate_real, from H5Aexists): the checksum block refuses it before HDF5 parses it
  std::filesystem::copy_file(dir + "fuzz_mode_file-3", tmp.file("m3.h5"));
  EXPECT_NE(fft::error_of([&] { io::read_mode_file(tmp.file("m3.h5")); }).find("checksum"), std::string::npos);
  // an OFF header asking for 66 GB, refused before assimp allocates it
  std::filesystem::copy_file(dir + "fuzz_mesh-2", tmp.file("huge.off"));
  EXPECT_NE(fft::error_of([&] { geometry::read_triangle_mesh(tmp.file("huge.off")); }).find("more than its"), std::string::npos);
  // the same without the OFF keyword (assimp then takes the first line as the counts): 26 GB
  std::filesystem::copy_file(dir + "fuzz_mesh-3", tmp.file("headless.off"));
  EXPECT_NE(fft::error_of([&] { geometry::read_triangle_mesh(tmp.file("headless.off")); }).find("more than its"), std::string::npos);
  // and with the vertex count glued to the keyword ("OFF2222..."): 28 GB
  std::filesystem::copy_file(dir + "fuzz_mesh-4", tmp.file("glued.off"));
  EXPECT_NE(fft::error_of([&] { geometry::read_triangle_mesh(tmp.file("glued.off")); }).find("more than its"), std::string::npos);
  // and with garbage inside the face count ("1 1111...1e\0\0\01111..."), which assimp reads as digits up to the garbage
  std::filesystem::copy_file(dir + "fuzz_mesh-5", tmp.file("garbled.off"));
  EXPECT_NE(fft::error_of([&] { geometry::read_triangle_mesh(tmp.file("garbled.off")); }).find("more than its"), std::string::npos);
}

TEST(Inputs, DefaultKernelSpacingCountsTheEnclosedVolume) {
  // 320 kernels per enclosed volume (docs/accuracy.md, real shapes): a regular octahedron of
  // half-diagonal a fills 1/6 of its bounding box, volume 4/3 a^3 (analytic), so its default
  // spacing is (4/3 a^3 / 320)^(1/3), 6^(1/3) = 1.82x finer than the bounding-box rule
  const double a = 0.7;
  geometry::TriangleMesh octahedron;
  octahedron.V.resize(6, 3);
  octahedron.V << a, 0, 0, -a, 0, 0, 0, a, 0, 0, -a, 0, 0, 0, a, 0, 0, -a;
  octahedron.F.resize(8, 3);
  octahedron.F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
  const auto solid = geometry::make_mesh_solid(octahedron, "octahedron");
  EXPECT_NEAR(solid->enclosed_volume(), 4.0 / 3.0 * a * a * a, 1e-12);
  const modes::BuildSettings resolved = modes::resolve(modes::BuildSettings{}, *solid);
  EXPECT_NEAR(resolved.kernel_spacing, std::cbrt(4.0 / 3.0 * a * a * a / 320.0), 1e-12);
  EXPECT_NEAR(resolved.quad_spacing, resolved.kernel_spacing / 4, 1e-15);
  // a box fills its bounding box: the beam keeps 0.25 m
  EXPECT_NEAR(modes::resolve(modes::BuildSettings{}, *modes::make_solid("box:5x1x1")).kernel_spacing, 0.25, 1e-12);
}
