#pragma once
// The extension module freeform._core (python/freeform/ wraps it): one unit per part of the
// C++ API it exposes, in pipeline order. Long calls release the GIL; FreeForm's errors become
// freeform.FreeFormError (a ValueError) with the C++ message.
#include <pybind11/pybind11.h>

#include <Eigen/Geometry>

#include <functional>
#include <string>

#include "freeform/sim/error_metrics.hpp"

namespace freeform::python {

/// Mode builds, build settings, mode sets and mode files (bind_build.cpp).
void bind_build(pybind11::module_& m);
/// Regions, motions and the simulator (bind_simulator.cpp).
void bind_simulator(pybind11::module_& m);
/// Several simulators stepped together in contact (bind_world.cpp).
void bind_world(pybind11::module_& m);
/// Scenes as ffsim runs them, trajectories, the FEM reference and the error metric (bind_scene.cpp).
void bind_scene(pybind11::module_& m);

/// A 4 x 4 rigid transform (last row 0 0 0 1, a rotation block), or an Error saying what is wrong.
Eigen::Isometry3d pose_from_matrix(const Eigen::Matrix4d& pose);

/// The error metric of ../shared/EVALUATION.md as a dict: normalized_mse, normalized_max, points,
/// length (bind_scene.cpp).
pybind11::dict metrics_dict(const sim::ErrorMetrics& metrics);

/// While alive, every FreeForm log message also goes to `callback(level, text)` (called with
/// the GIL held, from whichever thread logs); an empty callback changes nothing.
class LogForwarding {
public:
  explicit LogForwarding(pybind11::object callback);
  ~LogForwarding();
  LogForwarding(const LogForwarding&) = delete;
  LogForwarding& operator=(const LogForwarding&) = delete;

private:
  struct State;
  State* state_ = nullptr;
};

}  // namespace freeform::python
