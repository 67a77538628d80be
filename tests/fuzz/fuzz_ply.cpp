// PLY: header and body parsing, then the point cloud and splat readers on what parsed.
#include "freeform/geometry/gaussian_splats.hpp"
#include "freeform/geometry/point_cloud.hpp"
#include "freeform/formats/ply_file.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return fuzz::expect_clean([&] {
    const std::string path = fuzz::write_input(data, size, ".ply");
    freeform::formats::PlyFile ply = freeform::formats::read_ply_file(path);
    if (freeform::geometry::is_splat_layout(ply)) freeform::geometry::splats_from_ply(ply, path);
    else freeform::geometry::point_cloud_from_ply(ply, path);
  });
}
