#include "test_support.hpp"

#include <fstream>
#include <hdf5.h>

using namespace freeform;

namespace {
modes::ModeSet small_modes() {
  modes::BuildSettings s;
  s.input = "box:2x1x0.8";
  s.modes = 6;
  s.kernel_spacing = 0.3;
  s.held_regions = {geometry::Region::box({-1, -1, -1}, {0.2, 2, 2})};
  return modes::build_modes(s);
}
}  // namespace

TEST(ModeFile, RoundTrip) {
  fft::TempDir dir;
  const auto ms = small_modes();
  io::write_mode_file(ms, dir.file("m.h5"), dir.file("m.xdmf"));
  const auto back = io::read_mode_file(dir.file("m.h5"));
  EXPECT_EQ(back.quadrature.points, ms.quadrature.points);
  EXPECT_EQ(back.quadrature.volumes, ms.quadrature.volumes);
  EXPECT_EQ(back.materials.lame, ms.materials.lame);
  EXPECT_EQ(back.weights, ms.weights);
  EXPECT_EQ(back.eigen.eigenvalues, ms.eigen.eigenvalues);
  EXPECT_EQ(back.basis.coefficients, ms.basis.coefficients);
  EXPECT_EQ(back.basis.kernels.centres(), ms.basis.kernels.centres());
  ASSERT_EQ(back.basis.regions.held.size(), 1u);
  EXPECT_EQ(back.basis.regions.held[0].b, ms.basis.regions.held[0].b);
  EXPECT_EQ(back.settings.modes, 6);
  EXPECT_DOUBLE_EQ(back.settings.kernel_spacing, 0.3);
  // the basis read back evaluates to the stored weights
  const auto w = back.basis.evaluate(back.quadrature.points, -1, false);
  EXPECT_LT((w.W - back.weights).cwiseAbs().maxCoeff(), 1e-12);
  // the sidecar names the datasets
  std::ifstream x(dir.file("m.xdmf"));
  const std::string text((std::istreambuf_iterator<char>(x)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("m.h5:/quadrature/points"), std::string::npos);
  EXPECT_NE(text.find("mode_5"), std::string::npos);
  // nothing left behind under a temporary name
  for (const auto& e : std::filesystem::directory_iterator(dir.path))
    EXPECT_EQ(e.path().filename().string().find(".part-"), std::string::npos) << e.path();
}

TEST(ModeFile, OtherVersionIsRefused) {
  fft::TempDir dir;
  io::write_mode_file(small_modes(), dir.file("m.h5"));
  {
    hid_t f = H5Fopen(dir.file("m.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    hid_t g = H5Gopen2(f, "/meta", H5P_DEFAULT);
    hid_t a = H5Aopen(g, "format_version", H5P_DEFAULT);
    const long v = 99;
    H5Awrite(a, H5T_NATIVE_LONG, &v);
    H5Aclose(a);
    H5Gclose(g);
    H5Fclose(f);
  }
  // edited after ffbuild wrote it: the checksum block refuses it before HDF5 reads anything
  try {
    io::read_mode_file(dir.file("m.h5"));
    FAIL() << "expected freeform::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
  // resealed, as a file written by another FreeForm would be: the version check refuses it
  io::reseal_mode_file(dir.file("m.h5"));
  try {
    io::read_mode_file(dir.file("m.h5"));
    FAIL() << "expected freeform::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("version 99"), std::string::npos) << e.what();
  }
}

TEST(ModeFile, CorruptedOrForeignFilesAreRefused) {
  fft::TempDir dir;
  io::write_mode_file(small_modes(), dir.file("m.h5"));
  const auto size = std::filesystem::file_size(dir.file("m.h5"));
  std::filesystem::copy_file(dir.file("m.h5"), dir.file("cut.h5"));
  std::filesystem::resize_file(dir.file("cut.h5"), size / 2);
  EXPECT_THROW(io::read_mode_file(dir.file("cut.h5")), Error);
  std::ofstream(dir.file("text.h5")) << "not hdf5";
  EXPECT_THROW(io::read_mode_file(dir.file("text.h5")), Error);
  EXPECT_THROW(io::read_mode_file(dir.file("missing.h5")), Error);
  // one flipped byte anywhere after the checksum block (here: in the middle of the data)
  std::filesystem::copy_file(dir.file("m.h5"), dir.file("flip.h5"));
  {
    std::fstream io(dir.file("flip.h5"), std::ios::binary | std::ios::in | std::ios::out);
    io.seekg(std::streamoff(size / 2));
    char c = 0;
    io.read(&c, 1);
    c = char(c ^ 0x10);
    io.seekp(std::streamoff(size / 2));
    io.write(&c, 1);
  }
  try {
    io::read_mode_file(dir.file("flip.h5"));
    FAIL() << "expected freeform::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
  // and the intact file still reads (h5py and ParaView skip the user block as HDF5 does)
  EXPECT_NO_THROW(io::read_mode_file(dir.file("m.h5")));
}

TEST(ModeFile, UnwritableTargetLeavesNothing) {
  fft::TempDir dir;
  EXPECT_THROW(io::write_mode_file(small_modes(), dir.file("no/such/dir/m.h5")), Error);
}
