// ffsim: simulate a scene of objects from their mode files.
// Exit codes: 0 success, 2 usage error (bad option, scene field), 1 failure (files, numerics,
// a step that did not converge).
#include "cli_common.hpp"

#include <iostream>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/scene/scene.hpp"
#include "freeform/version.hpp"

namespace ff = freeform;

int main(int argc, char** argv) {
  CLI::App app{"ffsim " FREEFORM_VERSION ": reduced-order simulation of a scene (docs/scene.md) from ffbuild's mode files"};
  std::string scene_path, out_dir = "ffsim_out";
  bool list_settings = false;
  app.add_option("scene", scene_path, "scene JSON file");
  app.add_flag("--list-settings", list_settings, "print every scene setting (key, type, default, meaning) as docs/scene.md lists them, and exit");
  app.add_option("-o,--output", out_dir, "output directory (trajectory, meshes, VTU/PVD, PNG previews)");
  ff::cli::SceneOverrides overrides;
  ff::cli::add_scene_overrides(app, overrides);
  ff::cli::add_estimate_flag(app, overrides);
  ff::cli::CommonFlags common;
  ff::cli::add_common_flags(app, common, "ffsim " FREEFORM_VERSION);
  if (const auto code = ff::cli::parse(app, argc, argv)) return *code;
  if (list_settings) {
    std::cout << ff::settings_markdown(ff::scene::scene_settings_table()) << "\n"
              << ff::settings_markdown(ff::scene::ground_settings_table()) << "\n"
              << ff::settings_markdown(ff::scene::contact_settings_table()) << "\n"
              << ff::settings_markdown(ff::scene::collider_settings_table()) << "\n"
              << ff::settings_markdown(ff::sim::solver_settings_table()) << "\n"
              << ff::settings_markdown(ff::scene::estimate_settings_table()) << "\n"
              << ff::settings_markdown(ff::scene::object_settings_table()) << "\n"
              << ff::settings_markdown(ff::scene::output_settings_table());
    return 0;
  }
  if (scene_path.empty()) {
    std::cerr << "scene is required (ffsim SCENE.json); --help lists the options\n";
    return 2;
  }
  const auto parallelism = ff::cli::apply(common);
  auto log = ff::logger();
  ff::scene::Scene scene;
  if (const auto code = ff::cli::load_scene(scene_path, overrides, scene)) return *code;
  return ff::cli::guarded([&] {
    ff::Stopwatch total;
    const ff::scene::RunSummary s = ff::scene::run_scene(scene, out_dir);
    log->info("done: {} frames, {} steps in {:.3f} s of solving ({:.1f} steps/s), {:.2f} Newton iterations per step, "
              "{:.3f} s in all; outputs in {}",
              s.frames, s.steps, s.seconds, s.seconds > 0 ? double(s.steps) / s.seconds : 0.0, s.newton_per_step,
              total.seconds(), out_dir);
    if (s.not_converged > 0) {
      log->error("{} of {} steps did not converge (first: {})", s.not_converged, s.steps, s.failures.front());
      return 1;
    }
    return 0;
  });
}
