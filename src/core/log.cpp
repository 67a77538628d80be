#include "freeform/core/log.hpp"

#include <mutex>
#include <spdlog/sinks/stdout_color_sinks.h>

namespace freeform {

namespace {
std::mutex logger_mutex;
std::shared_ptr<spdlog::logger>& slot() {
  static std::shared_ptr<spdlog::logger> current;
  return current;
}
std::shared_ptr<spdlog::logger> make_default() {
  auto l = std::make_shared<spdlog::logger>("freeform", std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  l->set_pattern("[%^%l%$] %v");
  return l;
}
}  // namespace

std::shared_ptr<spdlog::logger> logger() {
  std::lock_guard<std::mutex> lock(logger_mutex);
  if (!slot()) slot() = make_default();
  return slot();
}

void set_logger(std::shared_ptr<spdlog::logger> replacement) {
  std::lock_guard<std::mutex> lock(logger_mutex);
  slot() = replacement ? std::move(replacement) : make_default();
}

}  // namespace freeform
