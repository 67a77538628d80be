// Build config JSON, then the settings checks a build runs before touching geometry.
#include "freeform/io/build_config.hpp"
#include "freeform/modes/build_modes.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return fuzz::expect_clean([&] {
    const auto s = freeform::io::parse_build_config(std::string(reinterpret_cast<const char*>(data), size), {}, "fuzz.json");
    freeform::modes::validate(s);
  });
}
