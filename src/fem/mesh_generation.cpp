// Tetrahedral meshing of closed surfaces with CGAL's 3D mesh generation (Mesh_3), for the FEM
// reference on real shapes. Sequential and with fixed criteria, so a mesh is reproducible.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Mesh_complex_3_in_triangulation_3.h>
#include <CGAL/Mesh_criteria_3.h>
#include <CGAL/Mesh_triangulation_3.h>
#include <CGAL/Polyhedral_mesh_domain_3.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/make_mesh_3.h>

#include <unordered_map>

#include "freeform/core/error.hpp"
#include "freeform/fem/tet_mesh.hpp"

namespace freeform::fem {
namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<K::Point_3>;
using Domain = CGAL::Polyhedral_mesh_domain_3<SurfaceMesh, K>;
using Tr = CGAL::Mesh_triangulation_3<Domain, CGAL::Default, CGAL::Sequential_tag>::type;
using C3t3 = CGAL::Mesh_complex_3_in_triangulation_3<Tr>;
using Criteria = CGAL::Mesh_criteria_3<Tr>;
}  // namespace

TetMesh mesh_closed_surface(const geometry::TriangleMesh& surface, double max_size, double approximation) {
  require(max_size > 0 && approximation > 0, "mesh_closed_surface: cell size and approximation must be positive");
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> vid(surface.V.rows());
  for (long i = 0; i < surface.V.rows(); ++i) vid[i] = sm.add_vertex(K::Point_3(surface.V(i, 0), surface.V(i, 1), surface.V(i, 2)));
  for (long f = 0; f < surface.F.rows(); ++f) {
    const auto face = sm.add_face(vid[surface.F(f, 0)], vid[surface.F(f, 1)], vid[surface.F(f, 2)]);
    require(face != SurfaceMesh::null_face(),
            "FEM meshing: triangle " + std::to_string(f) + " makes the surface non-manifold; the reference needs a closed manifold mesh");
  }
  require(CGAL::is_closed(sm), "FEM meshing: the surface has open boundaries; the reference needs a closed mesh");
  Domain domain(sm);
  using namespace CGAL::parameters;
  Criteria criteria(facet_angle = 25, facet_size = max_size, facet_distance = approximation,
                    cell_radius_edge_ratio = 2.5, cell_size = max_size);
  CGAL::get_default_random() = CGAL::Random(0);
  const C3t3 c3t3 = CGAL::make_mesh_3<C3t3>(domain, criteria, no_perturb(), no_exude());
  TetMesh mesh;
  std::unordered_map<Tr::Vertex_handle, long> index;
  std::vector<Vec3> points;
  std::vector<std::array<long, 4>> cells;
  for (auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c) {
    std::array<long, 4> t;
    for (int k = 0; k < 4; ++k) {
      const auto v = c->vertex(k);
      auto [it, inserted] = index.try_emplace(v, long(points.size()));
      if (inserted) {
        const auto& p = v->point();
        points.emplace_back(CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z()));
      }
      t[k] = it->second;
    }
    cells.push_back(t);
  }
  require(!cells.empty(), "FEM meshing produced no tetrahedra; lower element_size");
  mesh.vertices.resize(long(points.size()), 3);
  for (size_t i = 0; i < points.size(); ++i) mesh.vertices.row(long(i)) = points[i].transpose();
  mesh.tets.resize(long(cells.size()), 4);
  for (size_t t = 0; t < cells.size(); ++t) {
    auto v = cells[t];
    if (tet_volume(points[v[0]], points[v[1]], points[v[2]], points[v[3]]) < 0) std::swap(v[2], v[3]);
    mesh.tets.row(long(t)) << v[0], v[1], v[2], v[3];
  }
  return mesh;
}

}  // namespace freeform::fem
