// Scenes run as ffsim runs them, their trajectories, the FEM reference (ffref) and the error
// metric of ../shared/EVALUATION.md (ffcompare).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <filesystem>

#include "bindings.hpp"
#include "freeform/core/error.hpp"
#include "freeform/fem/fem_scene.hpp"
#include "freeform/io/trajectory_file.hpp"
#include "freeform/scene/scene.hpp"
#include "freeform/sim/error_metrics.hpp"

namespace py = pybind11;

namespace freeform::python {
namespace {

// The scene file with ffsim's overrides (--modes, --use-modes, --estimate-error).
scene::Scene load_scene(const std::string& path, const std::string& modes, long use_modes, bool estimate_error) {
  scene::Scene s = scene::read_scene(path);
  if (!modes.empty() || use_modes > 0) {
    require(s.objects.size() == 1, "modes and use_modes work with single-object scenes");
    if (!modes.empty()) s.objects[0].modes = modes;
    if (use_modes > 0) s.objects[0].use_modes = use_modes;
  }
  if (estimate_error) {
    require(s.is_static, "estimate_error works on static scenes (\"integrator\": \"static\")");
    s.estimate.enabled = true;
  }
  return s;
}

// The trajectory files a run of `s` wrote into `out_dir`, object by object.
std::vector<std::string> trajectory_paths(const scene::Scene& s, const std::string& out_dir) {
  std::vector<std::string> paths;
  for (size_t i = 0; i < s.objects.size(); ++i)
    paths.push_back((std::filesystem::path(out_dir) / scene::object_file_name(s.output.trajectory, i, s.objects.size())).string());
  return paths;
}

py::dict summary(const scene::RunSummary& r, const std::vector<std::string>& paths) {
  py::dict d;
  d["frames"] = r.frames;
  d["steps"] = r.steps;
  d["seconds"] = r.seconds;
  d["newton_per_step"] = r.newton_per_step;
  d["not_converged"] = r.not_converged;
  d["failures"] = r.failures;
  d["trajectories"] = paths;
  return d;
}

// frames x P x 3 from a list of P x 3 frames (an empty list: 0 x 0 x 3).
py::array_t<double> stack(const std::vector<RowMatrixX>& frames) {
  const long F = long(frames.size()), P = F > 0 ? frames[0].rows() : 0;
  py::array_t<double> out({F, P, 3L});
  auto v = out.mutable_unchecked<3>();
  for (long f = 0; f < F; ++f) {
    require(frames[size_t(f)].rows() == P, "the trajectory's frames hold different numbers of points");
    for (long p = 0; p < P; ++p)
      for (long d = 0; d < 3; ++d) v(f, p, d) = frames[size_t(f)](p, d);
  }
  return out;
}

}  // namespace

py::dict metrics_dict(const sim::ErrorMetrics& metrics) {
  py::dict d;
  d["normalized_mse"] = metrics.normalized_mse;
  d["normalized_max"] = metrics.normalized_max;
  d["points"] = metrics.points;
  d["length"] = metrics.length;
  return d;
}

void bind_scene(py::module_& m) {
  m.def(
      "run_scene",
      [](const std::string& path, const std::string& output, const std::string& modes, long use_modes, bool estimate_error) {
        const scene::Scene s = load_scene(path, modes, use_modes, estimate_error);
        py::gil_scoped_release unlocked;
        const scene::RunSummary r = scene::run_scene(s, output);
        py::gil_scoped_acquire locked;
        return summary(r, trajectory_paths(s, output));
      },
      py::arg("path"), py::arg("output"), py::arg("modes") = "", py::arg("use_modes") = 0, py::arg("estimate_error") = false,
      "Runs a scene file as ffsim does, writing its outputs into `output`.");

  m.def(
      "run_fem",
      [](const std::string& path, const std::string& output, double element_size, double tolerance) {
        const scene::Scene s = scene::read_scene(path);
        require(element_size >= 0, "element_size must be >= 0 (0: the shortest side / 6)");
        require(tolerance > 0, "tolerance must be > 0");
        fem::FemSceneSettings settings;
        settings.element_size = element_size;
        settings.tolerance = tolerance;
        py::gil_scoped_release unlocked;
        const fem::FemRunSummary r = fem::run_scene_fem(s, output, settings);
        py::gil_scoped_acquire locked;
        py::dict d = summary(r.run, trajectory_paths(s, output));
        d["nodes"] = r.nodes;
        d["elements"] = r.elements;
        d["free_dofs"] = r.free_dofs;
        d["element_size"] = r.element_size;
        d["mesh_seconds"] = r.mesh_seconds;
        return d;
      },
      py::arg("path"), py::arg("output"), py::arg("element_size") = 0.0, py::arg("tolerance") = 1e-10,
      "Runs a scene file with the full-order FEM reference as ffref does.");

  m.def(
      "read_trajectory",
      [](const std::string& path) {
        io::Trajectory t;
        {
          py::gil_scoped_release unlocked;
          t = io::read_trajectory(path);
        }
        py::dict d;
        d["time"] = py::cast(std::move(t.time));
        d["state"] = py::cast(std::move(t.z));
        d["probes"] = stack(t.probes);
        d["newton_iterations"] = py::cast(std::move(t.newton_iterations));
        d["contact_forces"] = stack(t.contact_forces);
        d["contact_bodies"] = t.contact_bodies;
        d["error_estimate"] = py::cast(std::move(t.error_estimate));
        d["error_estimate_columns"] = std::string(io::kEstimateColumns);
        d["modes_choice"] = t.modes_choice;
        return d;
      },
      py::arg("path"), "A trajectory file's frames as arrays (also one whose writer was killed).");

  m.def(
      "compare_positions",
      [](const Points& test, const Points& reference, double length, const std::optional<VectorX>& weights) {
        return metrics_dict(sim::compare_positions(test, reference, length, weights ? &*weights : nullptr));
      },
      py::arg("test"), py::arg("reference"), py::arg("length"), py::arg("weights") = py::none(),
      "The normalized MSE and max of ../shared/EVALUATION.md between two point sets (L = length).");
}

}  // namespace freeform::python
