// Regions, rigid motions, skinned points and the simulator (sim/simulator.hpp).
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include <Eigen/Geometry>

#include "bindings.hpp"
#include "freeform/core/error.hpp"
#include "freeform/io/build_config.hpp"
#include "freeform/sim/error_estimate.hpp"
#include "freeform/sim/simulator.hpp"

namespace py = pybind11;

namespace freeform::python {
namespace {

using geometry::Region;
using sim::HandleMatrix;
using sim::Simulator;
using sim::SimulatorOptions;
using sim::SkinnedPoints;

// A Python value as the setting value of `field`, or an Error naming its key.
template <class S>
SettingValue setting_value(const SettingField<S>& field, const py::handle& value) {
  const auto wrong = [&](const char* what) { return Error(field.key + " must be " + what); };
  switch (field.type) {
    case FieldType::Number:
      if (py::isinstance<py::bool_>(value) || !(py::isinstance<py::float_>(value) || py::isinstance<py::int_>(value)))
        throw wrong("a number");
      return value.cast<double>();
    case FieldType::Integer:
      if (py::isinstance<py::bool_>(value) || !py::isinstance<py::int_>(value)) throw wrong("an integer");
      return value.cast<long>();
    case FieldType::Boolean:
      if (!py::isinstance<py::bool_>(value)) throw wrong("true or false");
      return value.cast<bool>();
    case FieldType::Text:
    case FieldType::Choice:
      if (!py::isinstance<py::str>(value)) throw wrong("a string");
      return value.cast<std::string>();
    case FieldType::Vector3: return value.cast<Eigen::Vector3d>();
    case FieldType::Custom: break;
  }
  throw Error(field.key + " cannot be set from Python");
}

// Applies {name: value} to `settings` through its table, whose keys are `prefix` + name: the
// same checks and messages as the scene file's object of that name.
template <class S>
void apply_settings(const std::vector<SettingField<S>>& table, const std::string& prefix, const py::dict& values, S& settings) {
  for (const auto& [name, value] : values) {
    const std::string key = prefix + py::str(name).cast<std::string>();
    const auto field = std::find_if(table.begin(), table.end(), [&](const SettingField<S>& f) { return f.key == key; });
    if (field == table.end() || !field->set) throw Error("unknown field " + key);
    field->set(settings, setting_value(*field, value));
  }
}

// Rest points P x 3, or an Error saying the shape.
Points rest_points(const Points& points, const char* what) {
  require(points.allFinite(), std::string(what) + " must be finite");
  return points;
}

}  // namespace

Eigen::Isometry3d pose_from_matrix(const Eigen::Matrix4d& pose) {
  require(pose.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)), "a pose is a 4 x 4 rigid transform with last row 0 0 0 1");
  const Eigen::Matrix3d R = pose.topLeftCorner<3, 3>();
  require((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-9 && R.determinant() > 0,
          "a pose's upper-left 3 x 3 block must be a rotation");
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = R;
  iso.translation() = pose.topRightCorner<3, 1>();
  return iso;
}

void bind_simulator(py::module_& m) {
  py::class_<Region>(m, "Region", "A box, sphere or half-space of material (held, driven, pulled).")
      .def_static("box", &Region::box, py::arg("lo"), py::arg("hi"))
      .def_static("sphere", &Region::sphere, py::arg("centre"), py::arg("radius"))
      .def_static("half_space", &Region::half_space, py::arg("normal"), py::arg("offset"), "the set normal . X <= offset")
      .def_static("parse", [](const std::string& spec) { return io::parse_region_spec(spec, "region"); }, py::arg("spec"),
                  "box:X0,Y0,Z0,X1,Y1,Z1 | sphere:CX,CY,CZ,R | halfspace:NX,NY,NZ,D, as the tools' --held")
      .def("contains", [](const Region& r, const Points& x) {
            Eigen::Array<bool, Eigen::Dynamic, 1> inside(x.rows());
            for (long p = 0; p < x.rows(); ++p) inside(p) = r.contains(x.row(p).transpose());
            return inside;
          }, py::arg("points"))
      .def("to_dict", [](const Region& r) {
            // the region in the config and scene files' syntax (docs/config.md)
            const auto list = [](const Eigen::Vector3d& v) { return std::vector<double>{v.x(), v.y(), v.z()}; };
            py::dict d;
            switch (r.kind) {
              case Region::Kind::Box: d["type"] = "box", d["min"] = list(r.a), d["max"] = list(r.b); break;
              case Region::Kind::Sphere: d["type"] = "sphere", d["center"] = list(r.a), d["radius"] = r.scalar; break;
              case Region::Kind::HalfSpace: d["type"] = "half_space", d["normal"] = list(r.a), d["offset"] = r.scalar; break;
            }
            return d;
          })
      .def("__repr__", [](const Region& r) { return "<freeform.Region " + r.describe() + ">"; });

  py::class_<geometry::RigidMotion>(m, "RigidMotion",
                                    "A rotation about an axis through a centre and a translation: by angle/offset at load "
                                    "fraction 1 (static) or angular_rate/velocity (dynamics).")
      .def(py::init([](const Eigen::Vector3d& axis, const Eigen::Vector3d& center, double angular_rate, double angle,
                       const Eigen::Vector3d& velocity, const Eigen::Vector3d& offset) {
             require(axis.norm() > 0, "a rigid motion's axis must be nonzero");
             return geometry::RigidMotion{axis, center, angular_rate, angle, velocity, offset};
           }),
           py::arg("axis") = Eigen::Vector3d::UnitX(), py::arg("center") = Eigen::Vector3d::Zero(),
           py::arg("angular_rate") = 0.0, py::arg("angle") = 0.0, py::arg("velocity") = Eigen::Vector3d::Zero(),
           py::arg("offset") = Eigen::Vector3d::Zero())
      .def("at", &geometry::RigidMotion::at, py::arg("time"), py::arg("is_static"), "(R, t) with x = R X + t");

  py::class_<sim::StepReport>(m, "StepReport", "How a time step or load step went.")
      .def_readonly("iterations", &sim::StepReport::iterations)
      .def_readonly("factorizations", &sim::StepReport::factorizations)
      .def_readonly("converged", &sim::StepReport::converged)
      .def_readonly("gradient_norm", &sim::StepReport::gradient_norm)
      .def_readonly("initial_gradient_norm", &sim::StepReport::initial_gradient_norm)
      .def_readonly("energy", &sim::StepReport::energy)
      .def_readonly("elastic_energy", &sim::StepReport::elastic_energy)
      .def_readonly("kinetic_energy", &sim::StepReport::kinetic_energy)
      .def_readonly("message", &sim::StepReport::message)
      .def_readonly("energy_history", &sim::StepReport::energy_history)
      .def("__repr__", [](const sim::StepReport& r) {
        return "<freeform.StepReport converged=" + std::string(r.converged ? "True" : "False") +
               " iterations=" + std::to_string(r.iterations) + ">";
      });

  py::class_<SkinnedPoints>(m, "SkinnedPoints", "Rest points with their linear maps x = X + Z a (and F = I + Z B).")
      .def_readonly("rest", &SkinnedPoints::rest)
      .def_readonly("a", &SkinnedPoints::a, "4n x P")
      .def_readonly("B", &SkinnedPoints::B, "4n x 3P (empty without gradients)")
      .def("__len__", &SkinnedPoints::size)
      .def("positions", &SkinnedPoints::positions, py::arg("state"), "P x 3 deformed positions for the state Z (3 x 4n)")
      .def("deformation_gradients", [](const SkinnedPoints& s, const HandleMatrix& Z) {
            require(s.B.cols() == 3 * s.size(), "these points were skinned without gradients (skin(..., gradients=True))");
            Eigen::Matrix<double, Eigen::Dynamic, 9, Eigen::RowMajor> F(s.size(), 9);
            for (long p = 0; p < s.size(); ++p) {
              const Eigen::Matrix3d Fp = s.deformation_gradient(Z, p);
              for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c) F(p, 3 * r + c) = Fp(r, c);
            }
            return F;
          }, py::arg("state"), "P x 9 deformation gradients (row-major 3 x 3 each; reshape to P x 3 x 3)");

  py::class_<Simulator>(m, "Simulator")
      .def(py::init([](const modes::ModeSet& modes, bool is_static, double time_step, const Eigen::Vector3d& gravity,
                       const Eigen::Vector3d& initial_velocity, long use_modes, const std::string& cubature,
                       long cubature_points, const py::dict& solver) {
             SimulatorOptions o;
             o.is_static = is_static;
             require(time_step > 0, "time_step must be > 0 (got " + std::to_string(time_step) + ")");
             o.time_step = time_step;
             o.gravity = gravity;
             o.initial_velocity = initial_velocity;
             require(use_modes == -1 || (use_modes >= 1 && use_modes <= modes.weights.cols()),
                     "use_modes must be -1 (all) or in 1.." + std::to_string(modes.weights.cols()) + " (got " +
                         std::to_string(use_modes) + ")");
             o.use_modes = use_modes;
             o.cubature = parse_option<sim::CubatureMethod>(cubature, "cubature");
             require(cubature_points >= 0, "cubature_points must be >= 0 (0: automatic)");
             o.cubature_points = cubature_points;
             apply_settings(sim::solver_settings_table(), "solver.", solver, o.solver);
             py::gil_scoped_release unlocked;
             return std::make_unique<Simulator>(modes, o);
           }),
           py::arg("modes"), py::kw_only(), py::arg("static") = false, py::arg("time_step") = 1.0 / 60,
           py::arg("gravity") = Eigen::Vector3d::Zero(), py::arg("initial_velocity") = Eigen::Vector3d::Zero(),
           py::arg("use_modes") = -1, py::arg("cubature") = "auto", py::arg("cubature_points") = 0,
           py::arg("solver") = py::dict())
      .def("add_held", &Simulator::add_held, py::arg("region"))
      .def("add_driven", [](Simulator& s, const Region& r, const std::optional<geometry::RigidMotion>& motion) {
            return s.add_driven(r, motion.value_or(geometry::RigidMotion{}));
          }, py::arg("region"), py::arg("motion") = py::none())
      .def("set_driven_target", &Simulator::set_driven_target, py::arg("id"), py::arg("R"), py::arg("t"))
      .def("add_pull", [](Simulator& s, const Region& r, const Eigen::Vector3d& f) { s.add_pull(r, f); },
           py::arg("region"), py::arg("force"))
      .def("add_pull", [](Simulator& s, const Points& p, const Eigen::Vector3d& f) { s.add_pull(rest_points(p, "pull points"), f); },
           py::arg("points"), py::arg("force"))
      .def("set_ground", [](Simulator& s, const Points& samples, const Eigen::Vector3d& normal, double offset, double stiffness,
                            double distance, double friction, double slip_velocity) {
            s.set_ground(sim::GroundContact{normal, offset, stiffness, distance, friction, slip_velocity}, rest_points(samples, "samples"));
          }, py::arg("samples"), py::arg("normal") = Eigen::Vector3d::UnitY(), py::arg("offset") = 0.0,
          py::arg("stiffness") = 0.0, py::arg("distance") = 0.0, py::arg("friction") = 0.0, py::arg("slip_velocity") = 0.0)
      .def("ground_force", &Simulator::ground_force)
      .def("ground_gap", &Simulator::ground_gap)
      .def("add_collider", [](Simulator& s, const Points& V, const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>& F,
                              const Points& samples, const Eigen::Matrix4d& pose, double stiffness, double distance,
                              double friction, double slip_velocity, const std::string& name) {
            require(F.rows() > 0 && F.minCoeff() >= 0 && F.maxCoeff() < V.rows(), "collider faces must index its vertices");
            geometry::TriangleMesh mesh{V, F};
            return s.add_collider(mesh, sim::ColliderContact{stiffness, distance, friction, slip_velocity},
                                  rest_points(samples, "samples"), pose_from_matrix(pose), name);
          }, py::arg("vertices"), py::arg("faces"), py::arg("samples"), py::arg("pose") = Eigen::Matrix4d::Identity(),
          py::arg("stiffness") = 0.0, py::arg("distance") = 0.0, py::arg("friction") = 0.0, py::arg("slip_velocity") = 0.0,
          py::arg("name") = "collider")
      .def("set_collider_pose", [](Simulator& s, int id, const Eigen::Matrix4d& pose) { s.set_collider_pose(id, pose_from_matrix(pose)); },
           py::arg("id"), py::arg("pose"))
      .def("collider_force", &Simulator::collider_force, py::arg("id"))
      .def("collider_gap", &Simulator::collider_gap, py::arg("id"))
      .def("set_point_forces", &Simulator::set_point_forces, py::arg("points"), py::arg("forces"))
      .def(
          "add_energy_term",
          [](Simulator& s, py::function term) {
            // called from the solver's thread with the GIL released: take it for the call
            auto call = std::make_shared<py::function>(std::move(term));
            s.add_energy_term([call](const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian) {
              py::gil_scoped_acquire gil;
              const py::tuple out = (*call)(Z, gradient != nullptr, hessian != nullptr);
              require(out.size() == 3, "an energy term returns (energy, gradient or None, hessian or None)");
              const double E = out[0].cast<double>();
              if (gradient) {
                require(!out[1].is_none(), "the energy term was asked for its gradient and returned None");
                const MatrixX g = out[1].cast<MatrixX>();
                require(g.rows() == 3 && g.cols() == gradient->cols(), "an energy term's gradient is 3 x 4n");
                *gradient += g;
              }
              if (hessian) {
                require(!out[2].is_none(), "the energy term was asked for its Hessian and returned None");
                const MatrixX H = out[2].cast<MatrixX>();
                require(H.rows() == hessian->rows() && H.cols() == hessian->cols(), "an energy term's Hessian is 12n x 12n");
                *hessian += H;
              }
              return E;
            });
          },
          py::arg("term"),
          "An energy of the engine's own over the handles: term(Z, want_gradient, want_hessian) returns (E, dE/dZ "
          "(3 x 4n) or None, d2E/dz2 (12n x 12n, z[r * 4n + c] = Z[r, c]) or None), called once per evaluation.")
      .def("step", &Simulator::step, py::call_guard<py::gil_scoped_release>(), "One implicit Euler step.")
      .def("run_steps", [](Simulator& s, long steps) {
            require(steps >= 1, "steps must be >= 1");
            std::vector<sim::StepReport> reports;
            reports.reserve(size_t(steps));
            for (long k = 0; k < steps; ++k) reports.push_back(s.step());
            return reports;
          }, py::arg("steps"), py::call_guard<py::gil_scoped_release>(),
          "Several implicit Euler steps in one call (the GIL released once); their reports.")
      .def("solve_static", &Simulator::solve_static, py::arg("fraction"), py::call_guard<py::gil_scoped_release>(),
           "Static equilibrium at a load fraction.")
      .def_property_readonly("time", &Simulator::time)
      .def_property_readonly("handles", &Simulator::handles)
      .def_property_readonly("modes_used", &Simulator::modes_used)
      .def_property_readonly("state", [](const Simulator& s) -> HandleMatrix { return s.state(); }, "Z, 3 x 4n (a copy)")
      .def_property_readonly("velocity", [](const Simulator& s) -> HandleMatrix { return s.velocity(); }, "dZ/dt (a copy)")
      .def("set_state", &Simulator::set_state, py::arg("state"), py::arg("velocity"))
      .def("handle_weights", [](const Simulator& s, const Points& rest, bool gradients) {
            modes::HandleWeights w = s.handle_weights(rest, gradients);
            return py::make_tuple(py::cast(std::move(w.W)), gradients ? py::cast(std::move(w.gradient)) : py::object(py::none()));
          }, py::arg("rest"), py::arg("gradients") = false)
      .def("skin", &Simulator::skin, py::arg("rest"), py::arg("gradients") = false, py::call_guard<py::gil_scoped_release>())
      .def("positions", [](const Simulator& s, const Points& rest) { return s.skin(rest).positions(s.state()); },
           py::arg("rest"), "Deformed positions of rest points at the current state (skins them each call).")
      .def_property_readonly("elastic_energy", &Simulator::elastic_energy)
      .def_property_readonly("kinetic_energy", &Simulator::kinetic_energy)
      .def_property_readonly("mass", &Simulator::mass)
      .def_property_readonly("length", &Simulator::length)
      .def_property_readonly("reduced_mass", &Simulator::reduced_mass, py::return_value_policy::reference_internal)
      .def_property_readonly("cubature_points", [](const Simulator& s) { return long(s.cubature_report().points); })
      .def_property_readonly("notes", &Simulator::notes)
      .def("objective", [](Simulator& s, const HandleMatrix& Z, bool hessian) {
            HandleMatrix g(3, Z.cols());
            MatrixX H;
            const double E = s.objective(Z, &g, hessian ? &H : nullptr);
            return py::make_tuple(E, g, hessian ? py::cast(std::move(H)) : py::object(py::none()));
          }, py::arg("state"), py::arg("hessian") = false,
          "The step's objective at Z: energy, gradient (3 x 4n) and optionally Hessian (12n x 12n).");

  py::class_<sim::StaticErrorEstimator>(m, "ErrorEstimator",
                                        "An a-posteriori estimate of a static answer's error (docs/accuracy.md, "
                                        "\"Error estimates\"): a larger space of the same build, started from the answer.")
      .def(py::init([](const modes::ModeSet& file, const Simulator& reduced, double modes_factor, double kernel_refinement,
                       double tolerance) {
             sim::ErrorEstimateSettings settings;
             settings.modes_factor = modes_factor;
             settings.kernel_refinement = kernel_refinement;
             settings.tolerance = tolerance;
             require(reduced.options().is_static, "the error estimate is of static answers: the simulator must be static=True");
             py::gil_scoped_release unlocked;
             return std::make_unique<sim::StaticErrorEstimator>(
                 sim::make_error_estimator(file, reduced.modes_used(), reduced.options(), settings));
           }),
           py::arg("modes"), py::arg("reduced"), py::kw_only(), py::arg("modes_factor") = 4.0,
           py::arg("kernel_refinement") = 2.0, py::arg("tolerance") = 5e-6,
           "The estimator of `reduced`'s answers (a static simulator of `modes`); it rebuilds the larger space "
           "from the mode file's input.")
      .def_property_readonly("enlarged", &sim::StaticErrorEstimator::enlarged, py::return_value_policy::reference_internal,
                             "The larger space's simulator: give it the reduced simulator's held and driven regions and pulls.")
      .def(
          "estimate",
          [](sim::StaticErrorEstimator& e, const Simulator& reduced, double fraction, const Points& probes) {
            sim::ErrorEstimate r;
            {
              py::gil_scoped_release unlocked;
              r = e.estimate(reduced, fraction, probes);
            }
            py::dict d;
            d["modes"] = r.modes;
            d["enlarged_modes"] = r.enlarged_modes;
            d["probes"] = metrics_dict(r.probes);
            d["body"] = metrics_dict(r.body);
            d["probe_error"] = py::cast(std::move(r.probe_error));
            d["iterations"] = r.iterations;
            d["converged"] = r.converged;
            d["seconds"] = r.seconds;
            return d;
          },
          py::arg("reduced"), py::arg("fraction"), py::arg("probes"),
          "The error of reduced's current answer at load fraction `fraction`, at rest `probes` and over the body.");
}

}  // namespace freeform::python
