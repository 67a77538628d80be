#pragma once
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include "freeform/freeform.hpp"
#include "freeform/rkpm/rkpm_basis.hpp"

namespace fft {

inline freeform::Points random_points(long n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, unsigned seed = 7) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(0, 1);
  freeform::Points p(n, 3);
  for (long i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) p(i, d) = lo(d) + u(gen) * (hi(d) - lo(d));
  return p;
}

inline std::string shared_data(const std::string& relative) { return std::string(FREEFORM_SHARED_DATA) + "/" + relative; }

#define FF_REQUIRE_SHARED(path)                                                              \
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared test data not found: " << path

/// A command's exit code and its stdout and stderr together.
struct Run {
  int code;
  std::string output;
};
inline Run run_command(const std::string& command) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  std::string out;
  char buf[4096];
  while (pipe && fgets(buf, sizeof buf, pipe)) out += buf;
  const int status = pipe ? pclose(pipe) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}
/// A tool built beside ffbuild (ffsim, ffbench_locking, ...).
inline std::string tool_path(const std::string& name) {
  const std::string ffbuild = FFBUILD_PATH;
  return ffbuild.substr(0, ffbuild.rfind('/') + 1) + name;
}

/// A temporary directory removed at the end of the test.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    path = std::filesystem::temp_directory_path() /
           ("freeform-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter()++));
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::error_code ec; std::filesystem::remove_all(path, ec); }
  std::string file(const std::string& name) const { return (path / name).string(); }
  static int& counter() { static int c = 0; return c; }
};

/// The message of the freeform::Error `f` throws ("" if it does not throw).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const freeform::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace fft
