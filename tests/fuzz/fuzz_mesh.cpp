// Meshes through assimp (OFF here; the format comes from the extension), then the open-edge
// count and volume FreeForm computes on what was read.
#include "freeform/geometry/triangle_mesh.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return fuzz::expect_clean([&] {
    const auto mesh = freeform::geometry::read_triangle_mesh(fuzz::write_input(data, size, ".off"));
    freeform::geometry::count_open_edges(mesh);
    freeform::geometry::signed_volume(mesh);
  });
}
