#pragma once
// The library's logger. A host program can replace it (set_logger) to route FreeForm's
// messages into its own sinks; the CLI tools log to stderr.
#include <memory>
#include <spdlog/spdlog.h>

namespace freeform {

/// The logger used by every FreeForm function (named "freeform", stderr by default).
std::shared_ptr<spdlog::logger> logger();

/// Replaces the logger; pass nullptr to restore the default.
void set_logger(std::shared_ptr<spdlog::logger> replacement);

}  // namespace freeform
