// ffbuild as a user runs it: exit codes, messages, and no output file on any failure.
#include "test_support.hpp"

#include <fstream>

#include "freeform/io/mode_file.hpp"

namespace {
using fft::Run;
Run ffbuild(const std::string& args) { return fft::run_command(std::string(FFBUILD_PATH) + " " + args); }

struct BadCase {
  std::string name, args;
  int code;
  std::string message;
};
}  // namespace

TEST(FfbuildCli, BuildsTheBeamAndReportsDefaults) {
  fft::TempDir dir;
  const auto r = ffbuild("box:5x1x1 -m 6 -o " + dir.file("beam.h5"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir.file("beam.h5")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("beam.xdmf")));
  EXPECT_NE(r.output.find("kernel spacing 0.25 m"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("quadrature spacing 0.0625 m"), std::string::npos) << r.output;
}

// the same object in millimetres gets the same relative settings and scaled eigenvalues
TEST(FfbuildCli, DefaultsScaleWithTheObject) {
  fft::TempDir dir;
  ASSERT_EQ(ffbuild("box:5x1x1 -m 6 -o " + dir.file("m.h5")).code, 0);
  ASSERT_EQ(ffbuild("box:5000x1000x1000 -m 6 -o " + dir.file("mm.h5")).code, 0);
  const auto a = freeform::io::read_mode_file(dir.file("m.h5"));
  const auto b = freeform::io::read_mode_file(dir.file("mm.h5"));
  EXPECT_NEAR(b.settings.kernel_spacing, 1000 * a.settings.kernel_spacing, 1e-9);
  EXPECT_EQ(a.quadrature.size(), b.quadrature.size());
  for (int j = 1; j < 6; ++j) EXPECT_NEAR(b.eigen.eigenvalues(j) * 1e6, a.eigen.eigenvalues(j), 1e-8 * a.eigen.eigenvalues(j));
}

TEST(FfbuildCli, BadInputGetsOneClearErrorAndNoFile) {
  fft::TempDir dir;
  std::ofstream(dir.file("empty.obj")).close();
  std::ofstream(dir.file("nan.obj")) << "v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n";
  std::ofstream(dir.file("open.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  std::ofstream(dir.file("bad.json")) << R"({"modes": 6, "kernal": {"spacing": 0.2}})";
  std::ofstream(dir.file("badtype.json")) << R"({"material": {"E": "stiff"}})";
  std::ofstream(dir.file("notjson.json")) << "{modes: 6";
  const std::string out = " -o " + dir.file("out.h5");
  const std::vector<BadCase> cases = {
      {"missing file", dir.file("nope.obj") + out, 1, "does not exist"},
      {"empty file", dir.file("empty.obj") + out, 1, "empty"},
      {"nan coordinate", dir.file("nan.obj") + out, 1, ""},
      {"open mesh", dir.file("open.obj") + out, 1, "not closed"},
      {"m < 1", "box:1x1x1 -m 0" + out, 2, "--modes"},
      {"m > K", "box:1x1x1 -m 5000" + out, 1, "--modes"},
      {"E <= 0", "box:1x1x1 -E -5" + out, 2, "Young"},
      {"nu = 0.5", "box:1x1x1 --poisson 0.5" + out, 2, "Poisson"},
      {"nu < -1", "box:1x1x1 --poisson -1.5" + out, 2, "Poisson"},
      {"rho <= 0", "box:1x1x1 --density 0" + out, 2, "density"},
      {"unknown config key", "box:1x1x1 --config " + dir.file("bad.json") + out, 2, "unknown field kernal"},
      {"mistyped config value", "box:1x1x1 --config " + dir.file("badtype.json") + out, 2, "material.E must be a number"},
      {"config not JSON", "box:1x1x1 --config " + dir.file("notjson.json") + out, 2, "not valid JSON"},
      {"bad box", "box:1xax1" + out, 1, "not a number"},
      {"bad region", "box:1x1x1 --held cube:1,2" + out, 2, "unknown region kind"},
      {"unknown flag", "box:1x1x1 --frobnicate" + out, 2, ""},
      {"no output", "box:1x1x1", 2, "output"},
      {"output dir missing", "box:1x1x1 -o " + dir.file("no/dir/out.h5"), 2, "does not exist"},
  };
  for (const auto& c : cases) {
    const auto r = ffbuild(c.args);
    EXPECT_EQ(r.code, c.code) << c.name << ":\n" << r.output;
    if (!c.message.empty()) EXPECT_NE(r.output.find(c.message), std::string::npos) << c.name << ":\n" << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("out.h5"))) << c.name;
    for (const auto& e : std::filesystem::directory_iterator(dir.path))
      EXPECT_EQ(e.path().filename().string().find(".part-"), std::string::npos) << c.name;
  }
}

TEST(FfbuildCli, HelpAndVersion) {
  EXPECT_EQ(ffbuild("--help").code, 0);
  const auto v = ffbuild("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.output.find(FREEFORM_VERSION), std::string::npos);
}

TEST(FfbuildCli, ConfigMeshPathIsRelativeToTheConfigAndStoredAbsolute) {
  // the config names its mesh relative to itself; ffbuild runs from another folder, and the
  // mode file records an absolute path (ffsim's surfaces and ffref's meshing read it)
  fft::TempDir dir;
  std::filesystem::create_directories(dir.file("cfg"));
  std::filesystem::copy_file(std::string(FREEFORM_SOURCE_DIR) + "/data/meshes/spot.obj", dir.file("cfg/cow.obj"));
  std::ofstream(dir.file("cfg/build.json")) << R"({"input": "cow.obj", "modes": 4})";
  const auto r = ffbuild("-c " + dir.file("cfg/build.json") + " -o " + dir.file("cow.h5") + " --no-xdmf");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto ms = freeform::io::read_mode_file(dir.file("cow.h5"));
  EXPECT_TRUE(std::filesystem::path(ms.settings.input).is_absolute()) << ms.settings.input;
  EXPECT_TRUE(std::filesystem::equivalent(ms.settings.input, dir.file("cfg/cow.obj")));
}

TEST(FfbuildCli, BundledSplatBuildsAndSimulatesInItsOwnLayout) {
  // the quick start's splat: ffbuild from the PLY with its config, ffsim writes 3DGS files
  // whose header is the input's, byte for byte
  fft::TempDir dir;
  const std::string src = std::string(FREEFORM_SOURCE_DIR) + "/data/splats/";
  const auto r = ffbuild("--config " + src + "udon_build.json -o " + dir.file("udon.h5") + " --no-xdmf");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("Gaussian splats"), std::string::npos) << r.output;
  std::ifstream in(src + "udon_gravity.json");
  std::string scene((std::istreambuf_iterator<char>(in)), {});
  scene.replace(scene.find("../../out/udon_modes.h5"), 23, dir.file("udon.h5"));
  scene.replace(scene.find("\"frames\": 60"), 12, "\"frames\": 10");
  std::ofstream(dir.file("scene.json")) << scene;
  const std::string ffsim = std::string(FFBUILD_PATH).substr(0, std::string(FFBUILD_PATH).rfind('/')) + "/ffsim";
  ASSERT_EQ(std::system((ffsim + " " + dir.file("scene.json") + " -o " + dir.file("out") + " -q").c_str()), 0);
  auto header = [](const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(f)), {});
    return text.substr(0, text.find("end_header"));
  };
  const std::string out = dir.file("out/splats/object_00010.ply");
  ASSERT_TRUE(std::filesystem::exists(out));
  EXPECT_EQ(header(out), header(src + "udon_crop_3dgs.ply"));
  EXPECT_EQ(std::filesystem::file_size(out), std::filesystem::file_size(src + "udon_crop_3dgs.ply"));
}

TEST(FfbuildCli, BadGeometryFilesFailCleanly) {
  fft::TempDir dir;
  std::ofstream(dir.file("empty.ply")).flush();
  std::ofstream(dir.file("nan.xyz")) << "0 0 0\n1 nan 0\n0 1 0\n0 0 1\n";
  for (const std::string name : {"empty.ply", "nan.xyz"}) {
    const auto r = ffbuild(dir.file(name) + " -o " + dir.file("out.h5"));
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find(name), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("out.h5")));
  }
}
