// Mesh input through assimp (any format it reads), welded by exact position: formats such as
// STL store each triangle's corners separately, and assimp's own JoinIdenticalVertices keeps
// corners apart when their normals differ.
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <unordered_map>

#include "freeform/core/error.hpp"
#include "freeform/core/path.hpp"
#include "freeform/geometry/triangle_mesh.hpp"
#include "freeform/formats/ply_file.hpp"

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
/// vertex and face needs at least 2 bytes; PLY: the full layout check of formats/ply_file.hpp.
void check_header_counts(const std::string& path) {
  const std::string ext = lowercase_extension(path);
  const double size = double(std::filesystem::file_size(path));
  if (ext == ".ply") {
    formats::read_ply_file(path);
    return;
  }
  if (ext != ".off") return;
  // The counts as assimp's OFF reader finds them: the first two runs of digits after the
  // keyword (if any), whatever separates them, since it parses with strtoul10 and wraps around
  // in 32 bits. fuzz_mesh found three spellings that made it allocate 26-28 GB: no keyword
  // ("1 1e24 1"), the count glued to it ("OFF2222..."), and garbage inside a count
  // ("1 1111...1e\0\0\01111..."). Lines starting with '#' are comments.
  std::ifstream in(path, std::ios::binary);
  std::string head(4096, '\0');
  in.read(head.data(), std::streamsize(head.size()));
  head.resize(size_t(in.gcount()));
  size_t pos = 0;
  auto skip_comments_and_space = [&] {
    while (pos < head.size()) {
      if (std::isspace(static_cast<unsigned char>(head[pos]))) ++pos;
      else if (head[pos] == '#') pos = std::min(head.find('\n', pos), head.size());
      else break;
    }
  };
  skip_comments_and_space();
  const size_t keyword = head.find("OFF", pos);
  if (keyword != std::string::npos && keyword < head.find_first_of(" \t\r\n", pos)) pos = keyword + 3;
  std::string runs[2];
  for (auto& run : runs) {
    skip_comments_and_space();
    while (pos < head.size() && !std::isdigit(static_cast<unsigned char>(head[pos]))) {
      if (head[pos] == '\n') skip_comments_and_space();
      else ++pos;
    }
    while (pos < head.size() && std::isdigit(static_cast<unsigned char>(head[pos]))) run += head[pos++];
  }
  if (runs[1].empty()) return;  // no counts: let assimp say what is wrong
  const double nv = runs[0].size() > 12 ? 1e300 : std::stod(runs[0]);
  const double nf = runs[1].size() > 12 ? 1e300 : std::stod(runs[1]);
  require(2.0 * (nv + nf) <= size,
          "OFF file '" + path + "' declares " + runs[0].substr(0, 20) + " vertices and " + runs[1].substr(0, 20) +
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

bool is_closed_surface(const TriangleMesh& mesh) {
  TriangleMesh welded = mesh;
  std::map<std::array<double, 3>, int> index;
  std::vector<int> remap(size_t(mesh.V.rows()));
  for (long v = 0; v < mesh.V.rows(); ++v)
    remap[size_t(v)] = index.emplace(std::array<double, 3>{mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2)}, int(index.size())).first->second;
  for (long t = 0; t < welded.F.rows(); ++t)
    for (int k = 0; k < 3; ++k) welded.F(t, k) = remap[size_t(mesh.F(t, k))];
  return count_open_edges(welded) == 0;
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
