// Input provenance: a 64-bit xxHash of the input file, stored in the mode file's /meta.
#include <xxhash.h>

#include <cstdio>
#include <fstream>
#include <vector>

#include "freeform/core/hash.hpp"

namespace freeform {

std::string hash_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  XXH64_state_t* state = XXH64_createState();
  XXH64_reset(state, 0);
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), std::streamsize(buffer.size()));
    XXH64_update(state, buffer.data(), size_t(in.gcount()));
  }
  const XXH64_hash_t h = XXH64_digest(state);
  XXH64_freeState(state);
  char text[32];
  std::snprintf(text, sizeof text, "xxh64:%016llx", static_cast<unsigned long long>(h));
  return text;
}

}  // namespace freeform
