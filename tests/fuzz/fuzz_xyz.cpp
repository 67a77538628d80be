// XYZ point text.
#include "freeform/geometry/point_cloud.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return fuzz::expect_clean([&] { freeform::geometry::read_point_cloud(fuzz::write_input(data, size, ".xyz")); });
}
