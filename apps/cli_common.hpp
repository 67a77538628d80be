#pragma once
// What ffbuild and ffsim share: the common flags, parsing with exit code 2 on usage errors,
// and the thread limit.
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <memory>
#include <optional>

#include "freeform/core/error.hpp"
#include "freeform/core/settings_table.hpp"
#include "freeform/core/log.hpp"
#include "freeform/scene/scene.hpp"

namespace freeform::cli {

struct CommonFlags {
  int threads = 0;
  bool quiet = false;
  bool verbose = false;
};

inline void add_common_flags(CLI::App& app, CommonFlags& flags, const std::string& version) {
  app.add_option("--threads", flags.threads, "worker threads (0: all cores)")->check(CLI::NonNegativeNumber);
  app.add_flag("-q,--quiet", flags.quiet, "only warnings and errors");
  app.add_flag("-v,--verbose", flags.verbose, "also debug messages (each Newton iteration)");
  app.set_version_flag("--version", version);
}

/// Parses argv; returns the exit code to leave with (0 for --help/--version, 2 for usage
/// errors) or nothing to go on.
inline std::optional<int> parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return std::nullopt;
}

/// Applies --quiet and --threads; keep the returned object alive for the run.
inline std::unique_ptr<tbb::global_control> apply(const CommonFlags& flags) {
  if (flags.quiet) logger()->set_level(spdlog::level::warn);
  if (flags.verbose) logger()->set_level(spdlog::level::debug);
  const size_t n = flags.threads > 0 ? size_t(flags.threads) : size_t(tbb::info::default_concurrency());
  return std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, n);
}

/// --modes FILE / --use-modes M: run a single-object scene with another mode file or fewer
/// modes (sweeps over builds without a scene per build).
struct SceneOverrides {
  std::string modes;
  long use_modes = 0;
  bool estimate_error = false;
};

inline void add_scene_overrides(CLI::App& app, SceneOverrides& o) {
  app.add_option("--modes", o.modes, "use this mode file for the scene's object (single-object scenes)")->check(CLI::ExistingFile);
  app.add_option("--use-modes", o.use_modes, "use the first M modes of the mode file")->check(CLI::PositiveNumber);
}

/// The reduced runs' flags beyond those of every scene run (ffsim, ffcompare).
inline void add_estimate_flag(CLI::App& app, SceneOverrides& o) {
  app.add_flag("--estimate-error", o.estimate_error,
               "static scenes: estimate each object's error at the last load step without a reference (estimate.enabled)");
}

/// Reads the scene and applies the overrides into `scene`; on a bad scene logs why and returns
/// exit code 2.
inline std::optional<int> load_scene(const std::string& path, const SceneOverrides& o, scene::Scene& scene) {
  try {
    scene = scene::read_scene(path);
    if (!o.modes.empty() || o.use_modes != 0) {
      if (scene.objects.size() != 1) throw Error("--modes and --use-modes work with single-object scenes");
      if (!o.modes.empty()) scene.objects[0].modes = o.modes;
      if (o.use_modes > 0) scene.objects[0].use_modes = o.use_modes;
    }
    if (o.estimate_error) {
      if (!scene.is_static) throw Error("--estimate-error works on static scenes (\"integrator\": \"static\")");
      scene.estimate.enabled = true;
    }
  } catch (const Error& e) {
    logger()->error("{}", e.what());
    return 2;
  }
  return std::nullopt;
}

/// A flag's text as the value of its setting's table row (numbers whole, nothing trailing).
template <class S>
SettingValue setting_value(const SettingField<S>& field, const std::string& text) {
  const auto bad = [&](const char* what) { return Error(field.flag + " '" + text + "' is not " + what); };
  try {
    size_t used = 0;
    if (field.type == FieldType::Number) {
      const double v = std::stod(text, &used);
      if (used == text.size()) return v;
      throw bad("a number");
    }
    if (field.type == FieldType::Integer) {
      const long v = std::stol(text, &used);
      if (used == text.size()) return v;
      throw bad("an integer");
    }
  } catch (const std::logic_error&) {  // stod/stol: not a number, or out of range
    throw bad(field.type == FieldType::Number ? "a number" : "an integer");
  }
  return text;
}

/// Runs `body` (which returns an exit code); a freeform::Error or any other exception is logged
/// and gives exit code 1. With a settings table, an error that names a setting also names its flag.
template <typename Body, class S>
int guarded(const std::vector<SettingField<S>>& table, Body&& body) {
  try {
    return body();
  } catch (const Error& e) {
    logger()->error("{}{}", e.what(), flag_hint(table, e.what()));
  } catch (const std::exception& e) {
    logger()->error("unexpected failure: {}", e.what());
  }
  return 1;
}

template <typename Body>
int guarded(Body&& body) {
  return guarded(std::vector<SettingField<int>>{}, std::forward<Body>(body));
}

}  // namespace freeform::cli
