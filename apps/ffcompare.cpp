// ffcompare: run a scene reduced (ffsim) and full-order (ffref) and print the error of
// ../shared/EVALUATION.md at the probe points (normalized MSE and max, with N and L) at the
// last frame, beside both run times. --reference reuses an earlier FEM trajectory.
// Exit codes: 0 success, 2 usage error, 1 failure.
#include <filesystem>
#include <fstream>

#include <cmath>

#include <nlohmann/json.hpp>

#include "cli_common.hpp"
#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/fem/fem_scene.hpp"
#include "freeform/io/mode_file.hpp"
#include "freeform/io/trajectory_file.hpp"
#include "freeform/sim/error_metrics.hpp"
#include "freeform/version.hpp"

namespace ff = freeform;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  CLI::App app{"ffcompare " FREEFORM_VERSION ": reduced against full-order FEM on one scene (docs/accuracy.md)"};
  std::string scene_path, out_dir = "ffcompare_out", reference, json_path;
  ff::fem::FemSceneSettings settings;
  app.add_option("scene", scene_path, "scene JSON file (every object needs a probes file)")->required();
  app.add_option("-o,--output", out_dir, "output directory (reduced/ and fem/ trajectories)");
  app.add_option("--fem-size", settings.element_size, "FEM tet edge length (m); 0: shortest side / 6")->check(CLI::NonNegativeNumber);
  app.add_option("--fem-tolerance", settings.tolerance, "FEM Newton tolerance (times L)")->check(CLI::PositiveNumber);
  app.add_option("--reference", reference, "an FEM trajectory of this scene from an earlier ffref/ffcompare run (single object)")
      ->check(CLI::ExistingFile);
  app.add_option("--json", json_path, "also write the figures to this JSON file");
  ff::cli::SceneOverrides overrides;
  ff::cli::add_scene_overrides(app, overrides);
  ff::cli::add_estimate_flag(app, overrides);
  ff::cli::CommonFlags common;
  ff::cli::add_common_flags(app, common, "ffcompare " FREEFORM_VERSION);
  if (const auto code = ff::cli::parse(app, argc, argv)) return *code;
  const auto parallelism = ff::cli::apply(common);
  auto log = ff::logger();
  ff::scene::Scene scene;
  if (const auto code = ff::cli::load_scene(scene_path, overrides, scene)) return *code;
  try {
    for (size_t i = 0; i < scene.objects.size(); ++i)
      ff::require(!scene.objects[i].probes.empty(), "objects[" + std::to_string(i) + "] has no \"probes\" file; ffcompare "
                                                    "compares positions at probe points");
    ff::require(reference.empty() || scene.objects.size() == 1, "--reference works with single-object scenes");
  } catch (const ff::Error& e) {
    log->error("{}", e.what());
    return 2;
  }
  return ff::cli::guarded(ff::fem::fem_settings_table(), [&] {
    const std::string red_dir = (fs::path(out_dir) / "reduced").string(), fem_dir = (fs::path(out_dir) / "fem").string();
    const ff::scene::RunSummary red = ff::scene::run_scene(scene, red_dir);
    double fem_seconds = 0;
    long fem_dofs = 0;
    if (reference.empty()) {
      const ff::fem::FemRunSummary fem = ff::fem::run_scene_fem(scene, fem_dir, settings);
      if (fem.run.not_converged > 0) throw ff::Error("the FEM reference did not converge: " + fem.run.failures.front());
      fem_seconds = fem.run.seconds;
      fem_dofs = fem.free_dofs;
    }
    if (red.not_converged > 0) log->warn("the reduced run has {} unconverged steps (first: {})", red.not_converged, red.failures.front());
    nlohmann::json out = nlohmann::json::array();
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      const std::string name = ff::scene::object_file_name(scene.output.trajectory, i, scene.objects.size());
      const ff::io::Trajectory a = ff::io::read_trajectory((fs::path(red_dir) / name).string());
      const ff::io::Trajectory b = ff::io::read_trajectory(reference.empty() ? (fs::path(fem_dir) / name).string() : reference);
      ff::require(!a.probes.empty() && a.probes.size() == b.probes.size(),
                  "the reduced and FEM trajectories have different frame counts (" + std::to_string(a.probes.size()) + " vs " +
                      std::to_string(b.probes.size()) + "); is --reference from this scene?");
      const ff::modes::ModeSet ms = ff::io::read_mode_file(scene.objects[i].modes);
      long used = scene.objects[i].use_modes > 0 ? std::min<long>(scene.objects[i].use_modes, ms.weights.cols()) : ms.weights.cols();
      // the run's estimate of its own error, when it made one (the last frame's row), and the m it chose
      const bool estimated = a.error_estimate.rows() > 0 && !std::isnan(a.error_estimate.bottomRows(1)(0, 2));
      if (estimated) used = long(a.error_estimate.bottomRows(1)(0, 0));
      const ff::sim::ErrorMetrics last = ff::sim::compare_positions(a.probes.back(), b.probes.back(), ms.bounding_length);
      double worst_max = 0;
      for (size_t f = 0; f < a.probes.size(); ++f)
        worst_max = std::max(worst_max, ff::sim::compare_positions(a.probes[f], b.probes[f], ms.bounding_length).normalized_max);
      // the modes' build; the dynamics cubature's fit (a stage of its own) is reported beside it
      double build_seconds = 0, cubature_seconds = 0;
      for (const auto& [stage, t] : ms.timings) (stage == "cubature" ? cubature_seconds : build_seconds) += t;
      std::printf("object %zu (%s, m = %ld): normalized MSE %.3e, normalized max %.3e at the last frame (N = %ld, L = %.4g m); "
                  "worst normalized max over frames %.3e\n",
                  i, ms.settings.input.c_str(), used, last.normalized_mse, last.normalized_max, last.points,
                  last.length, worst_max);
      nlohmann::json row = {{"object", i}, {"input", ms.settings.input}, {"modes", used},
                            {"normalized_mse", last.normalized_mse}, {"normalized_max", last.normalized_max},
                            {"worst_normalized_max", worst_max}, {"points", last.points}, {"length", last.length},
                            {"build_seconds", build_seconds}, {"cubature_seconds", cubature_seconds}};
      if (estimated) {
        const auto e = a.error_estimate.bottomRows(1);
        // effectivity: estimated over true error (1 is exact; the estimate's goal is 0.5 .. 2)
        const double eff_mse = e(0, 2) / last.normalized_mse, eff_max = e(0, 3) / last.normalized_max;
        std::printf("object %zu: estimated normalized MSE %.3e (effectivity %.2f), normalized max %.3e (effectivity %.2f), "
                    "against %ld modes in %.2f s\n",
                    i, e(0, 2), eff_mse, e(0, 3), eff_max, long(e(0, 1)), e(0, 6));
        row["estimated_mse"] = e(0, 2);
        row["estimated_max"] = e(0, 3);
        row["estimated_body_mse"] = e(0, 4);
        row["estimated_body_max"] = e(0, 5);
        row["effectivity_mse"] = eff_mse;
        row["effectivity_max"] = eff_max;
        row["enlarged_modes"] = long(e(0, 1));
        row["estimate_seconds"] = e(0, 6);
        if (!a.modes_choice.empty()) row["modes_choice"] = a.modes_choice;
      }
      out.push_back(row);
    }
    std::printf("reduced: %ld steps in %.3f s (%.3g ms per step); FEM: %.3f s%s\n", red.steps, red.seconds,
                red.steps ? 1e3 * red.seconds / double(red.steps) : 0.0, fem_seconds,
                reference.empty() ? (" (" + std::to_string(fem_dofs) + " free dofs)").c_str() : " (reused --reference)");
    if (!json_path.empty()) {
      nlohmann::json doc = {{"objects", out}, {"reduced_seconds", red.seconds}, {"reduced_steps", red.steps},
                            {"fem_seconds", fem_seconds}, {"fem_free_dofs", fem_dofs}};
      std::ofstream(json_path) << doc.dump(2) << "\n";
    }
    return 0;
  });
}
