// Inside/outside of a closed mesh along lines parallel to x, with CGAL's AABB tree.
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "freeform/core/error.hpp"
#include "freeform/geometry/mesh_solid.hpp"

namespace freeform::geometry {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Triangle = Kernel::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

class MeshSolid final : public Solid {
public:
  MeshSolid(TriangleMesh mesh, std::string name) : mesh_(std::move(mesh)), name_(std::move(name)) {
    triangles_.reserve(size_t(mesh_.F.rows()));
    for (long f = 0; f < mesh_.F.rows(); ++f) {
      auto p = [&](int c) {
        const auto r = mesh_.V.row(mesh_.F(f, c));
        return Kernel::Point_3(r(0), r(1), r(2));
      };
      triangles_.emplace_back(p(0), p(1), p(2));
    }
    tree_.insert(triangles_.cbegin(), triangles_.cend());
    tree_.build();
    for (long v = 0; v < mesh_.V.rows(); ++v) box_.extend(mesh_.V.row(v).transpose());
    volume_ = std::abs(signed_volume(mesh_));
    jitter_ = 1e-7 * box_.longest_side();
  }

  AABB bounds() const override { return box_; }
  double enclosed_volume() const override { return volume_; }
  std::string describe() const override {
    return "closed mesh '" + name_ + "' (" + std::to_string(mesh_.V.rows()) + " vertices, " +
           std::to_string(mesh_.F.rows()) + " triangles)";
  }

  void line_crossings(double y, double z, std::vector<double>& xs) const override {
    // A line through an edge or vertex can meet two triangles at one point or graze the
    // surface; such hits are merged, and a line that still has an odd count is moved by a
    // tiny offset (1e-7 of the object's size) and cast again.
    for (int attempt = 0; attempt < 4; ++attempt) {
      const double yy = y + attempt * jitter_ * 0.7548776662, zz = z + attempt * jitter_ * 0.5698402910;
      cast(yy, zz, xs);
      if (xs.size() % 2 == 0) return;
    }
    xs.clear();  // give up on this line: treated as outside (a measure-zero set of lines)
  }

private:
  void cast(double y, double z, std::vector<double>& xs) const {
    xs.clear();
    const Kernel::Line_3 line(Kernel::Point_3(0, y, z), Kernel::Vector_3(1, 0, 0));
    std::vector<Tree::Primitive_id> hits;
    tree_.all_intersected_primitives(line, std::back_inserter(hits));
    for (const auto& id : hits) {
      const Triangle& t = *id;
      // x where the plane of t meets the line; a triangle parallel to the line is skipped
      const Kernel::Vector_3 n = CGAL::cross_product(t[1] - t[0], t[2] - t[0]);
      if (std::abs(n.x()) < 1e-300) continue;
      const double x = t[0].x() - (n.y() * (y - t[0].y()) + n.z() * (z - t[0].z())) / n.x();
      xs.push_back(x);
    }
    std::sort(xs.begin(), xs.end());
    const double merge = 1e-12 * box_.longest_side();
    std::vector<double> merged;
    merged.reserve(xs.size());
    for (double x : xs)
      if (merged.empty() || x - merged.back() > merge) merged.push_back(x);
    xs.swap(merged);
  }

  TriangleMesh mesh_;
  std::string name_;
  std::vector<Triangle> triangles_;
  Tree tree_;
  AABB box_;
  double volume_ = 0;
  double jitter_ = 0;
};
}  // namespace

std::unique_ptr<Solid> make_mesh_solid(TriangleMesh mesh, const std::string& name) {
  long example = -1;
  const long open = count_open_edges(mesh, &example);
  if (open > 0) {
    const auto p = mesh.V.row(example);
    throw Error("mesh '" + name + "' is not closed: " + std::to_string(open) +
                " edges are not shared by exactly two triangles (one at vertex " + std::to_string(example) +
                ", (" + std::to_string(p(0)) + ", " + std::to_string(p(1)) + ", " + std::to_string(p(2)) +
                ")); a closed (watertight) mesh is needed to tell inside from outside");
  }
  return std::make_unique<MeshSolid>(std::move(mesh), name);
}

}  // namespace freeform::geometry
