// Mode files (HDF5): a corrupted or foreign file must be refused, never read past its data.
#include "freeform/io/mode_file.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return fuzz::expect_clean([&] { freeform::io::read_mode_file(fuzz::write_input(data, size, ".h5")); });
}
