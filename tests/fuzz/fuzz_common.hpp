#pragma once
// libFuzzer harnesses write each input to a file (FreeForm's readers take paths, as users'
// files do) and call one reader; freeform::Error is the expected answer to bad bytes, any other
// exception, crash, leak or sanitizer report is a finding.
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <unistd.h>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"

namespace fuzz {

/// A per-process scratch file with the given extension, rewritten for every input.
inline std::string write_input(const uint8_t* data, size_t size, const std::string& extension) {
  static const std::string base = "/tmp/freeform-fuzz-" + std::to_string(::getpid());
  const std::string path = base + extension;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return path;
}

inline void quiet() {
  static bool done = false;
  if (!done) freeform::logger()->set_level(spdlog::level::off), done = true;
}

template <class F>
int expect_clean(F&& f) {
  quiet();
  try {
    f();
  } catch (const freeform::Error&) {
  }
  return 0;
}

}  // namespace fuzz
