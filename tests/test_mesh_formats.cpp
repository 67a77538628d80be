// The mesh formats ffbuild reads (OBJ, STL, PLY, OFF, glTF): the bundled OBJ is converted with
// assimp's exporter, each file is read back through read_triangle_mesh, and the enclosed
// volume must agree with the OBJ's (stats.json of the shared data: 0.718259 m^3).
#include "test_support.hpp"

#include <fstream>

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

using namespace freeform;

TEST(MeshFormats, EveryFormatReadsToTheSameVolume) {
  fft::TempDir dir;
  const std::string obj = std::string(FREEFORM_SOURCE_DIR) + "/data/meshes/spot.obj";
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(obj, aiProcess_Triangulate);
  ASSERT_NE(scene, nullptr);
  Assimp::Exporter exporter;
  const std::vector<std::pair<std::string, std::string>> formats = {
      {"stl", "spot.stl"}, {"stlb", "spot_binary.stl"}, {"ply", "spot.ply"}, {"plyb", "spot_binary.ply"},
      {"gltf2", "spot.gltf"}, {"glb2", "spot.glb"}};
  const double reference = std::abs(geometry::signed_volume(geometry::read_triangle_mesh(obj)));
  EXPECT_NEAR(reference, 0.718259, 1e-5);
  // assimp writes no OFF: write it by hand, with a nonzero edge count in the header as some
  // files have (pinion.off of the shared data)
  {
    const auto m = geometry::read_triangle_mesh(obj);
    std::ofstream off(dir.file("spot.off"));
    off << "OFF\n" << m.V.rows() << " " << m.F.rows() << " " << 3 * m.F.rows() / 2 << "\n";
    off.precision(17);
    for (long v = 0; v < m.V.rows(); ++v) off << m.V(v, 0) << " " << m.V(v, 1) << " " << m.V(v, 2) << "\n";
    for (long f = 0; f < m.F.rows(); ++f) off << "3 " << m.F(f, 0) << " " << m.F(f, 1) << " " << m.F(f, 2) << "\n";
  }
  std::vector<std::string> files = {"spot.off"};
  for (const auto& [id, name] : formats) {
    ASSERT_EQ(exporter.Export(scene, id, dir.file(name)), aiReturn_SUCCESS) << id << ": " << exporter.GetErrorString();
    files.push_back(name);
  }
  for (const auto& name : files) {
    const auto mesh = geometry::read_triangle_mesh(dir.file(name));
    EXPECT_EQ(geometry::count_open_edges(mesh), 0) << name;
    EXPECT_NEAR(std::abs(geometry::signed_volume(mesh)), reference, 1e-5 * reference) << name;
    // and it builds a solid
    EXPECT_NO_THROW(geometry::make_mesh_solid(mesh, name)) << name;
  }
}
