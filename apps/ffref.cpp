// ffref: run a scene with the full-order FEM reference (quadratic tetrahedra, docs/fem.md)
// instead of the reduced model; writes the same trajectory layout with the probe positions.
// Exit codes: 0 success, 2 usage error, 1 failure (files, numerics, a step that did not converge).
#include "cli_common.hpp"

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/fem/fem_scene.hpp"
#include "freeform/version.hpp"

namespace ff = freeform;

int main(int argc, char** argv) {
  CLI::App app{"ffref " FREEFORM_VERSION ": full-order FEM reference run of a scene (docs/fem.md)"};
  std::string scene_path, out_dir = "ffref_out";
  ff::fem::FemSceneSettings settings;
  app.add_option("scene", scene_path, "scene JSON file")->required();
  app.add_option("-o,--output", out_dir, "output directory (trajectory)");
  app.add_option("--fem-size", settings.element_size, "tet edge length before quadratic elevation (m); 0: shortest side / 6")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--fem-tolerance", settings.tolerance, "Newton: largest node move below this times L")
      ->check(CLI::PositiveNumber);
  ff::cli::SceneOverrides overrides;
  ff::cli::add_scene_overrides(app, overrides);
  ff::cli::CommonFlags common;
  ff::cli::add_common_flags(app, common, "ffref " FREEFORM_VERSION);
  if (const auto code = ff::cli::parse(app, argc, argv)) return *code;
  const auto parallelism = ff::cli::apply(common);
  auto log = ff::logger();
  ff::scene::Scene scene;
  if (const auto code = ff::cli::load_scene(scene_path, overrides, scene)) return *code;
  return ff::cli::guarded(ff::fem::fem_settings_table(), [&] {
    const ff::fem::FemRunSummary s = ff::fem::run_scene_fem(scene, out_dir, settings);
    log->info("done: {} steps in {:.3f} s ({:.2f} Newton iterations per step), {} quadratic tets, {} free dofs; outputs in {}",
              s.run.steps, s.run.seconds, s.run.newton_per_step, s.elements, s.free_dofs, out_dir);
    if (s.run.not_converged > 0) {
      log->error("{} of {} steps did not converge (first: {})", s.run.not_converged, s.run.steps, s.run.failures.front());
      return 1;
    }
    return 0;
  });
}
