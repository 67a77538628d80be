#pragma once
// Outputs are written under a temporary name beside the target and renamed into place only
// when complete, so an interrupted or failed write never leaves a partial file at the target.
#include <filesystem>
#include <string>
#include <unistd.h>

#include "freeform/core/error.hpp"

namespace freeform::formats {

class AtomicOutput {
public:
  explicit AtomicOutput(std::string target) : target_(std::move(target)) {
    namespace fs = std::filesystem;
    const fs::path t(target_);
    const fs::path dir = t.has_parent_path() ? t.parent_path() : fs::path(".");
    require(fs::is_directory(dir), "output directory '" + dir.string() + "' does not exist; check -o");
    temp_ = (dir / ("." + t.filename().string() + ".part-" + std::to_string(::getpid()))).string();
  }
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;
  ~AtomicOutput() {
    if (!committed_) {
      std::error_code ec;
      std::filesystem::remove(temp_, ec);
    }
  }
  /// Where to write now.
  const std::string& temp_path() const { return temp_; }
  const std::string& target() const { return target_; }
  /// Moves the finished file into place.
  void commit() {
    std::error_code ec;
    std::filesystem::rename(temp_, target_, ec);
    require(!ec, "cannot move the finished output to '" + target_ + "': " + ec.message());
    committed_ = true;
  }

private:
  std::string target_, temp_;
  bool committed_ = false;
};

}  // namespace freeform::formats
