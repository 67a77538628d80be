// Materials from the data: E, nu and rho per point from the input PLY's vertex properties. A
// two-material body given as per-point E must build the same modes as the region override
// that describes the same split, and bad properties are clear errors.
#include "test_support.hpp"

#include "freeform/formats/ply_file.hpp"

using namespace freeform;

namespace {

/// A volumetric point cloud of the box [0,1] x [0,0.5] x [0,0.5] on a grid of spacing h
/// (layers at (i + 1/2) h), with a float property E: soft for x < 0.5, stiff beyond. The
/// layers sit symmetrically about x = 0.5, so every point's nearest sample lies on its side.
formats::PlyFile two_material_cloud(double h, double soft, double stiff) {
  formats::PlyFile ply;
  ply.format = formats::PlyFormat::BinaryLittleEndian;
  formats::PlyElement v;
  v.name = "vertex";
  for (const char* n : {"x", "y", "z", "E"}) v.properties.push_back({n, formats::PlyType::Float32});
  v.values.resize(4);
  v.list_offsets.resize(4);
  v.list_items.resize(4);
  for (int i = 0; i < int(std::lround(1.0 / h)); ++i)
    for (int j = 0; j < int(std::lround(0.5 / h)); ++j)
      for (int k = 0; k < int(std::lround(0.5 / h)); ++k) {
        const double x = (i + 0.5) * h;
        v.values[0].push_back(x);
        v.values[1].push_back((j + 0.5) * h);
        v.values[2].push_back((k + 0.5) * h);
        v.values[3].push_back(x < 0.5 ? soft : stiff);
      }
  v.count = long(v.values[0].size());
  ply.elements.push_back(v);
  return ply;
}

}  // namespace

TEST(MaterialSamples, TwoMaterialsFromThePointsBuildTheModesOfTheRegionOverride) {
  fft::TempDir dir;
  formats::write_ply_file(dir.file("two.ply"), two_material_cloud(0.05, 1e5, 2e6));
  modes::BuildSettings b;
  b.input = dir.file("two.ply");
  b.modes = 6;
  b.fit_cubature = false;
  b.material.youngs = 1e5;
  b.volume.alpha = 0.1;  // twice the samples' spacing: one wrap of the solid
  modes::BuildSettings by_points = b, by_region = b;
  by_points.youngs_property = "E";
  material::MaterialOverride stiff;
  stiff.region = geometry::Region::half_space({-1, 0, 0}, -0.5);  // x >= 0.5
  stiff.youngs = 2e6;
  by_region.material_overrides = {stiff};
  const modes::ModeSet a = modes::build_modes(by_points), r = modes::build_modes(by_region), h = modes::build_modes(b);
  ASSERT_EQ(a.quadrature.size(), r.quadrature.size());
  EXPECT_EQ(a.materials.lame, r.materials.lame);  // every quadrature point on its side
  EXPECT_EQ(a.materials.density, r.materials.density);
  for (long k = 0; k < 6; ++k) EXPECT_NEAR(a.eigen.eigenvalues(k), r.eigen.eigenvalues(k), 1e-9 * std::abs(r.eigen.eigenvalues(5)));
  // and the property did something: the homogeneous soft body is far softer
  EXPECT_LT(h.eigen.eigenvalues(5), 0.8 * a.eigen.eigenvalues(5));
  // the record keeps the property's name, for a rebuild
  fft::TempDir out;
  io::write_mode_file(a, out.file("a.h5"), "");
  EXPECT_EQ(io::read_mode_file(out.file("a.h5")).settings.youngs_property, "E");
}

TEST(MaterialSamples, MissingPropertiesAndBadValuesAreClearErrors) {
  fft::TempDir dir;
  formats::write_ply_file(dir.file("two.ply"), two_material_cloud(0.1, 1e5, -3.0));
  modes::BuildSettings b;
  b.input = dir.file("two.ply");
  b.modes = 4;
  b.fit_cubature = false;
  b.volume.alpha = 0.2;
  b.youngs_property = "stiffness";
  const std::string missing = fft::error_of([&] { modes::build_modes(b); });
  EXPECT_NE(missing.find("material.E_property names the property 'stiffness'"), std::string::npos) << missing;
  b.youngs_property = "E";
  const std::string negative = fft::error_of([&] { modes::build_modes(b); });
  EXPECT_NE(negative.find("property 'E'"), std::string::npos) << negative;
  EXPECT_NE(negative.find("must be > 0"), std::string::npos) << negative;
  b.input = "box:1x1x1";
  EXPECT_NE(fft::error_of([&] { modes::build_modes(b); }).find("material.E_property"), std::string::npos);
}
