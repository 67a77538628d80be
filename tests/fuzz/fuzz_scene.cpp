// Scene JSON (strict reader, regions, motions, outputs).
#include "freeform/scene/scene.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return fuzz::expect_clean([&] {
    freeform::scene::parse_scene(std::string(reinterpret_cast<const char*>(data), size), "/tmp", "fuzz.json");
  });
}
