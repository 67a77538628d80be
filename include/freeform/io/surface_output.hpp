#pragma once
// Deformed geometry out: OBJ and binary PLY per frame (ordinary viewers), VTU per frame with
// a PVD collection (ParaView), and PNG previews. Every file is written under a temporary name
// and renamed when complete.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "freeform/geometry/triangle_mesh.hpp"

namespace freeform::io {

void write_obj(const std::string& path, const geometry::TriangleMesh& mesh);
void write_ply(const std::string& path, const geometry::TriangleMesh& mesh);
/// VTK XML unstructured grid of triangles, with the displacement as a point field.
void write_vtu(const std::string& path, const geometry::TriangleMesh& mesh, const geometry::TriangleMesh& rest);
/// A ParaView collection: (time, file relative to the PVD) pairs.
void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& entries);

/// An RGB PNG of width x height pixels, rows top to bottom, 3 bytes per pixel.
void write_png_rgb(const std::string& path, int width, int height, const std::vector<unsigned char>& rgb);

/// An orthographic, flat-shaded picture of one or more meshes (e.g. rest in grey and deformed in
/// colour), looking along -view_direction, written as an RGB PNG of width x height pixels.
void write_png_preview(const std::string& path, const std::vector<geometry::TriangleMesh>& meshes,
                       const std::vector<std::array<unsigned char, 3>>& colours, const Eigen::Vector3d& view_direction,
                       int width = 800, int height = 600);

/// The surface of the box [lo, hi] as a triangle mesh with `resolution` cells along the longest
/// side (so that it bends visibly).
geometry::TriangleMesh box_surface(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int resolution);

}  // namespace freeform::io
