// Several objects stepped together with contact between them (sim/world.hpp).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "freeform/core/error.hpp"
#include "freeform/io/surface_output.hpp"
#include "freeform/sim/world.hpp"

namespace py = pybind11;

namespace freeform::python {

void bind_world(py::module_& m) {
  m.def(
      "box_surface",
      [](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int divisions) {
        require(divisions >= 1, "divisions must be >= 1");
        require((hi - lo).minCoeff() > 0, "a box's hi corner must exceed its lo corner on every axis");
        geometry::TriangleMesh mesh = io::box_surface(lo, hi, divisions);
        return py::make_tuple(py::cast(std::move(mesh.V)), py::cast(std::move(mesh.F)));
      },
      py::arg("lo"), py::arg("hi"), py::arg("divisions") = 1,
      "The surface of the box [lo, hi], each face split into divisions x divisions squares of two triangles: "
      "(vertices, faces).");

  py::class_<sim::World>(m, "World",
                         "Dynamic simulators stepped together in one world, in contact with each other; each keeps "
                         "its own frame, placed in the world by a rigid placement.")
      .def(py::init([](double distance, double stiffness, double friction, double slip_velocity) {
             require(distance >= 0 && stiffness >= 0 && friction >= 0 && slip_velocity >= 0,
                     "world contact settings must be >= 0 (0: automatic)");
             return std::make_unique<sim::World>(sim::WorldContact{distance, stiffness, friction, slip_velocity});
           }),
           py::kw_only(), py::arg("distance") = 0.0, py::arg("stiffness") = 0.0, py::arg("friction") = 0.0,
           py::arg("slip_velocity") = 0.0)
      .def(
          "add_object",
          [](sim::World& w, sim::Simulator& s, const Eigen::Matrix4d& placement, const Points& vertices,
             const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>& faces, const std::string& name) {
            require(faces.rows() > 0 && faces.minCoeff() >= 0 && faces.maxCoeff() < vertices.rows(),
                    "surface faces must index its vertices");
            return w.add_object(s, pose_from_matrix(placement), geometry::TriangleMesh{vertices, faces}, name);
          },
          // the world steps the simulator it holds: Python keeps it alive as long as the world
          py::keep_alive<1, 2>(), py::arg("simulator"), py::arg("placement"), py::arg("vertices"), py::arg("faces"),
          py::arg("name"),
          "Adds a dynamic simulator (stepped only through the world from now on), placed by a 4 x 4 rigid "
          "placement, touching the others through its rest surface (the vertices are its contact points).")
      .def("set_friction", &sim::World::set_friction, py::arg("a"), py::arg("b"), py::arg("mu"))
      .def("step", &sim::World::step, py::call_guard<py::gil_scoped_release>(), "One implicit Euler step of every object.")
      .def_property_readonly("objects", &sim::World::objects)
      .def("object", &sim::World::object, py::arg("i"), py::return_value_policy::reference_internal)
      .def("contact_force", &sim::World::contact_force, py::arg("i"), "the other objects' force on object i (N, world)")
      .def_property_readonly("contact_gap", &sim::World::contact_gap);
}

}  // namespace freeform::python
