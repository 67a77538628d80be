// Mesh input through assimp (any format it reads), welded by exact position: formats such as
// STL store each triangle's corners separately, and assimp's own JoinIdenticalVertices keeps
// corners apart when their normals differ.
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <unordered_map>

#include "freeform/core/error.hpp"
#include "freeform/core/path.hpp"
#include "freeform/geometry/triangle_mesh.hpp"
#include "freeform/io/ply_file.hpp"

namespace freeform::geometry {

namespace {
struct PositionHash {
  size_t operator()(const std::array<double, 3>& p) const {
    size_t h = 1469598103934665603ull;
    for (double v : p) h = (h ^ std::hash<double>{}(v)) * 1099511628211ull;
    return h;
  }
};
}  // namespace

namespace {
/// Counts in a header that the file cannot hold are refused before assimp allocates from them
/// (fuzz_mesh found an OFF header asking for 66 GB). OFF: "nv nf ne" after the keyword, each
/// vertex and face needs at least 2 bytes; PLY: the full layout check of io/ply_file.hpp.
void check_header_counts(const std::string& path) {
  const std::string ext = lowercase_extension(path);
  const double size = double(std::filesystem::file_size(path));
  if (ext == ".ply") {
    io::read_ply_file(path);
    return;
  }
  if (ext != ".off") return;
  std::ifstream in(path);
  std::string word;
  in >> word;
  double nv = 0, nf = 0;
  if (word.find("OFF") == std::string::npos) {
    // assimp also reads an OFF file without the keyword, taking the first line as the counts
    // (fuzz_mesh: "1 1e24 1" made it allocate 26 GB)
    char* end = nullptr;
    nv = std::strtod(word.c_str(), &end);
    if (end == word.c_str() || *end != '\0') return;  // not a count: let assimp say what is wrong
    if (!(in >> nf)) return;
  } else {
    if (word.size() > 3 && std::isdigit(static_cast<unsigned char>(word[0]))) return;
    if (!(in >> nv >> nf)) return;
  }
  require(nv >= 0 && nf >= 0 && 2.0 * (nv + nf) <= size,
          "OFF file '" + path + "' declares " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
              " faces, more than its " + std::to_string(long(size)) + " bytes can hold (truncated or corrupted)");
}
}  // namespace

TriangleMesh read_triangle_mesh(const std::string& path) {
  namespace fs = std::filesystem;
  require(fs::exists(path), "input file '" + path + "' does not exist");
  require(fs::is_regular_file(path), "input '" + path + "' is not a regular file");
  {
    std::ifstream probe(path, std::ios::binary);
    require(probe.good(), "input file '" + path + "' cannot be opened for reading");
  }
  require(fs::file_size(path) > 0, "input file '" + path + "' is empty");
  check_header_counts(path);

  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure | aiProcess_Triangulate | aiProcess_SortByPType);
  require(scene != nullptr, "cannot read mesh '" + path + "': " + importer.GetErrorString());
  require(scene->mNumMeshes > 0, "mesh file '" + path + "' holds no triangle mesh");

  std::unordered_map<std::array<double, 3>, int, PositionHash> index_of;
  std::vector<std::array<double, 3>> vertices;
  std::vector<std::array<int, 3>> faces;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    std::vector<int> remap(mesh->mNumVertices);
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      const std::array<double, 3> key{double(p.x), double(p.y), double(p.z)};
      require(std::isfinite(key[0]) && std::isfinite(key[1]) && std::isfinite(key[2]),
              "mesh '" + path + "' has a non-finite coordinate at vertex " + std::to_string(v) +
                  " of mesh " + std::to_string(m));
      auto [it, inserted] = index_of.emplace(key, int(vertices.size()));
      if (inserted) vertices.push_back(key);
      remap[v] = it->second;
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      std::array<int, 3> t{remap[face.mIndices[0]], remap[face.mIndices[1]], remap[face.mIndices[2]]};
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;  // collapsed by welding
      faces.push_back(t);
    }
  }
  require(!faces.empty(), "mesh file '" + path + "' has no triangles");
  TriangleMesh out;
  out.V.resize(long(vertices.size()), 3);
  for (size_t i = 0; i < vertices.size(); ++i)
    for (int d = 0; d < 3; ++d) out.V(long(i), d) = vertices[i][size_t(d)];
  out.F.resize(long(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i)
    for (int d = 0; d < 3; ++d) out.F(long(i), d) = faces[i][size_t(d)];
  return out;
}

long count_open_edges(const TriangleMesh& mesh, long* example_edge_vertex) {
  std::map<std::pair<int, int>, int> uses;
  for (long f = 0; f < mesh.F.rows(); ++f)
    for (int e = 0; e < 3; ++e) {
      int a = mesh.F(f, e), b = mesh.F(f, (e + 1) % 3);
      if (a > b) std::swap(a, b);
      ++uses[{a, b}];
    }
  long open = 0;
  for (const auto& [edge, count] : uses)
    if (count != 2) {
      if (open == 0 && example_edge_vertex) *example_edge_vertex = edge.first;
      ++open;
    }
  return open;
}

double signed_volume(const TriangleMesh& mesh) {
  double six_v = 0;
  for (long f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

}  // namespace freeform::geometry
