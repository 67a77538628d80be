#pragma once
#include <string>

namespace freeform {

/// "xxh64:<16 hex digits>" of a file's bytes, or "" if it cannot be read.
std::string hash_file(const std::string& path);

}  // namespace freeform
