#pragma once
// File-name helpers shared by the readers that pick a format from the extension.
#include <cctype>
#include <filesystem>
#include <string>

namespace freeform {

/// The extension of `path` with its dot, lower-cased (".PLY" -> ".ply"; "" when there is none).
inline std::string lowercase_extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

}  // namespace freeform
