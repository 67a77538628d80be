// Mode builds from files, primitives and arrays; the mode set's arrays; mode files.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <filesystem>

#include "bindings.hpp"
#include "freeform/core/error.hpp"
#include "freeform/formats/ply_file.hpp"
#include "freeform/geometry/gaussian_splats.hpp"
#include "freeform/io/build_config.hpp"
#include "freeform/io/mode_file.hpp"
#include "freeform/modes/build_settings.hpp"
#include "freeform/pipeline/build.hpp"

namespace py = pybind11;

namespace freeform::python {
namespace {

using modes::BuildSettings;
using modes::ModeSet;
using RowMatrix3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

// The settings a build gets: the config file (if any), then `settings_json` on top of it, read
// by the config file's own reader, so a keyword argument is checked by the same code and says
// the same as the same key in a file. The input becomes absolute, as ffbuild records it.
BuildSettings build_settings(const std::string& config_path, const std::string& settings_json) {
  BuildSettings s;
  if (!config_path.empty()) s = io::read_build_config(config_path, s);
  s = io::parse_build_config(settings_json, s, "keyword arguments");
  if (!s.input.empty() && !modes::is_primitive(s.input) && std::filesystem::exists(s.input))
    s.input = std::filesystem::absolute(s.input).lexically_normal().string();
  require(!s.input.empty(), "no input: pass a mesh, point cloud or splat file or \"box:LXxLYxLZ\" (or set \"input\" in the config)");
  modes::validate(s);
  return s;
}

formats::PlyProperty scalar(const std::string& name, formats::PlyType type = formats::PlyType::Float32) {
  formats::PlyProperty p;
  p.name = name;
  p.type = type;
  return p;
}

void add_column(formats::PlyElement& e, const std::string& name, const Eigen::Ref<const VectorX>& values,
                formats::PlyType type = formats::PlyType::Float32) {
  e.properties.push_back(scalar(name, type));
  e.values.emplace_back(values.data(), values.data() + values.size());
}

void require_rows(const char* what, long rows, long expected) {
  require(rows == expected, std::string(what) + " has " + std::to_string(rows) + " rows; expected " +
                                std::to_string(expected) + " (one per point)");
}

// A binary PLY of a triangle mesh: vertex x, y, z (double) and face vertex_indices (int).
void write_mesh_input(const std::string& path, const Points& V, const RowMatrix3i& F) {
  require(V.rows() >= 4 && F.rows() >= 4, "a mesh needs at least 4 vertices and 4 triangles");
  require(F.minCoeff() >= 0 && F.maxCoeff() < V.rows(), "faces index vertices outside 0.." + std::to_string(V.rows() - 1));
  require(V.allFinite(), "vertices must be finite");
  formats::PlyFile ply;
  formats::PlyElement vertex;
  vertex.name = "vertex";
  vertex.count = V.rows();
  for (int d = 0; d < 3; ++d) add_column(vertex, std::string(1, "xyz"[d]), V.col(d), formats::PlyType::Float64);
  formats::PlyElement face;
  face.name = "face";
  face.count = F.rows();
  formats::PlyProperty list = scalar("vertex_indices", formats::PlyType::Int32);
  list.is_list = true;
  face.properties.push_back(list);
  face.values.emplace_back();
  face.list_offsets.emplace_back();
  face.list_items.emplace_back();
  for (long f = 0; f <= F.rows(); ++f) face.list_offsets[0].push_back(3 * f);
  for (long f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) face.list_items[0].push_back(F(f, k));
  ply.elements = {vertex, face};
  formats::write_ply_file(path, ply);
}

// A binary PLY point cloud: x, y, z and, when given, nx, ny, nz.
void write_point_cloud_input(const std::string& path, const Points& P, const Points& normals) {
  require(P.rows() >= 4, "a point cloud needs at least 4 points");
  require(P.allFinite(), "points must be finite");
  if (normals.rows() > 0) require_rows("normals", normals.rows(), P.rows());
  formats::PlyFile ply;
  formats::PlyElement vertex;
  vertex.name = "vertex";
  vertex.count = P.rows();
  for (int d = 0; d < 3; ++d) add_column(vertex, std::string(1, "xyz"[d]), P.col(d));
  for (int d = 0; d < 3 && normals.rows() > 0; ++d)
    add_column(vertex, std::string("n") + "xyz"[d], normals.col(d));
  ply.elements = {vertex};
  formats::write_ply_file(path, ply);
}

// A 3DGS splat PLY in the Inria layout: centres, log scales, quaternions (w, x, y, z), opacity
// logits and degree-0 colour coefficients (f_dc), as trained splats store them.
void write_splat_input(const std::string& path, const Points& centres, const Points& scales,
                       const Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>& rotations,
                       const VectorX& opacities, const Points& colours) {
  const long n = centres.rows();
  require(n >= 4, "splats need at least 4 Gaussians");
  require_rows("scales", scales.rows(), n);
  require_rows("rotations", rotations.rows(), n);
  require_rows("opacities", opacities.size(), n);
  if (colours.rows() > 0) require_rows("colours", colours.rows(), n);
  require(centres.allFinite() && scales.allFinite() && rotations.allFinite(), "splat centres, scales and rotations must be finite");
  require(scales.minCoeff() > 0, "splat scales are standard deviations and must be > 0");
  require(opacities.minCoeff() > 0 && opacities.maxCoeff() < 1, "splat opacities must lie in (0, 1)");
  formats::PlyFile ply;
  formats::PlyElement vertex;
  vertex.name = "vertex";
  vertex.count = n;
  for (int d = 0; d < 3; ++d) add_column(vertex, std::string(1, "xyz"[d]), centres.col(d));
  const Points dc = colours.rows() > 0 ? colours : Points::Zero(n, 3);
  for (int d = 0; d < 3; ++d) add_column(vertex, "f_dc_" + std::to_string(d), dc.col(d));
  add_column(vertex, "opacity", (opacities.array() / (1 - opacities.array())).log().matrix());
  for (int d = 0; d < 3; ++d) add_column(vertex, "scale_" + std::to_string(d), scales.col(d).array().log().matrix());
  for (int d = 0; d < 4; ++d) add_column(vertex, "rot_" + std::to_string(d), rotations.col(d));
  ply.elements = {vertex};
  formats::write_ply_file(path, ply);
}

const char* kind_name(geometry::InputKind kind) {
  switch (kind) {
    case geometry::InputKind::Box: return "box";
    case geometry::InputKind::Mesh: return "mesh";
    case geometry::InputKind::PointCloud: return "point_cloud";
    case geometry::InputKind::Splats: return "splats";
  }
  return "";
}

}  // namespace

void bind_build(py::module_& m) {
  m.def("build_settings_json", [](const std::string& config, const std::string& settings_json) {
        return io::build_config_to_json(build_settings(config, settings_json));
      },
      py::arg("config"), py::arg("settings_json"),
      "Every setting of the build these arguments ask for, as the config file's JSON (defaults filled in).");
  m.def("build_settings_markdown", [] { return settings_markdown(modes::build_settings_table(), true); },
        "Every build setting (key, flag, type, default, meaning), as docs/config.md lists them.");

  py::class_<ModeSet, std::shared_ptr<ModeSet>> modeset(m, "ModeSet", "What a mode build produces and a mode file holds.");
  // Arrays are views of the mode set's memory (read-only, no copy), alive as long as it is.
  modeset
      .def_property_readonly("modes", [](const ModeSet& s) { return long(s.weights.cols()); }, "m, the eigenmodes kept")
      .def_property_readonly("driven_handles", [](const ModeSet& s) { return long(s.driven_weights.cols()); })
      .def_property_readonly("eigenvalues", [](const ModeSet& s) -> const VectorX& { return s.eigen.eigenvalues; },
                             py::return_value_policy::reference_internal, "lambda_j (1/s^2), ascending")
      .def_property_readonly("residuals", [](const ModeSet& s) -> const VectorX& { return s.eigen.residuals; },
                             py::return_value_policy::reference_internal)
      .def_property_readonly("weights", [](const ModeSet& s) -> const RowMatrixX& { return s.weights; },
                             py::return_value_policy::reference_internal, "Q x m mode weights at the quadrature points")
      .def_property_readonly("driven_weights", [](const ModeSet& s) -> const RowMatrixX& { return s.driven_weights; },
                             py::return_value_policy::reference_internal, "Q x n_driven")
      .def_property_readonly("coefficients", [](const ModeSet& s) -> const MatrixX& { return s.basis.coefficients; },
                             py::return_value_policy::reference_internal, "K x m: W_j = sum_k C_kj Psi_k")
      .def_property_readonly("kernel_centres", [](const ModeSet& s) -> const Points& { return s.basis.kernels.centres(); },
                             py::return_value_policy::reference_internal)
      .def_property_readonly("quadrature_points", [](const ModeSet& s) -> const Points& { return s.quadrature.points; },
                             py::return_value_policy::reference_internal, "Q x 3 (m)")
      .def_property_readonly("quadrature_volumes", [](const ModeSet& s) -> const VectorX& { return s.quadrature.volumes; },
                             py::return_value_policy::reference_internal, "Q (m^3)")
      .def_property_readonly("density", [](const ModeSet& s) -> const VectorX& { return s.materials.density; },
                             py::return_value_policy::reference_internal, "Q (kg/m^3)")
      .def_property_readonly(
          "lame", [](const ModeSet& s) -> const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>& { return s.materials.lame; },
          py::return_value_policy::reference_internal, "Q x 2: lambda, mu (Pa)")
      .def_property_readonly("cubature_points", [](const ModeSet& s) { return s.cubature.source; },
                             "quadrature indices of the stored dynamics cubature (empty when not fitted)")
      .def_property_readonly("cubature_weights", [](const ModeSet& s) -> const VectorX& { return s.cubature.weights; },
                             py::return_value_policy::reference_internal)
      .def_property_readonly("settings_json", [](const ModeSet& s) { return io::build_config_to_json(s.settings); },
                             "the build's settings with every automatic value resolved (config JSON)")
      .def_property_readonly("input_kind", [](const ModeSet& s) { return std::string(kind_name(s.input_kind)); })
      .def_property_readonly("volume_method", [](const ModeSet& s) { return s.volume_method; })
      .def_property_readonly("enclosed_volume", [](const ModeSet& s) { return s.enclosed_volume; })
      .def_property_readonly("bounding_length", [](const ModeSet& s) { return s.bounding_length; }, "L (m)")
      .def_property_readonly("active_kernels", [](const ModeSet& s) { return s.active_kernels; })
      .def_property_readonly("spurious_modes", [](const ModeSet& s) { return s.spurious_modes; })
      .def_property_readonly("object_points", [](const ModeSet& s) { return s.object_points; })
      .def_property_readonly("warnings", [](const ModeSet& s) { return s.warnings; })
      .def_property_readonly("timings", [](const ModeSet& s) { return s.timings; }, "(stage, seconds) pairs")
      .def(
          "evaluate",
          [](const ModeSet& s, const Points& points, long use_modes, bool gradients) {
            modes::HandleWeights w;
            {
              py::gil_scoped_release unlocked;
              w = s.basis.evaluate(points, use_modes, gradients);
            }
            return py::make_tuple(py::cast(std::move(w.W)), gradients ? py::cast(std::move(w.gradient)) : py::object(py::none()));
          },
          py::arg("points"), py::arg("use_modes") = -1, py::arg("gradients") = true,
          "Weights (P x n) and their gradients (P x 3n: handle j's in columns 3j..3j+2) of the first use_modes "
          "modes and every driven handle at rest points; a point the kernels do not reach is an error.")
      .def("write", [](const ModeSet& s, const std::string& path, const std::string& xdmf) {
            py::gil_scoped_release unlocked;
            io::write_mode_file(s, path, xdmf);
          },
          py::arg("path"), py::arg("xdmf") = "", "Writes the mode file (HDF5, atomically), and an XDMF sidecar when named.");

  m.def("read_modes", [](const std::string& path) {
        py::gil_scoped_release unlocked;
        return std::make_shared<ModeSet>(io::read_mode_file(path));
      },
      py::arg("path"), "Reads a mode file (checksum verified).");

  m.def(
      "build",
      [](const std::string& config, const std::string& settings_json, py::object log_callback) {
        const BuildSettings s = build_settings(config, settings_json);
        LogForwarding forward(std::move(log_callback));
        py::gil_scoped_release unlocked;
        return std::make_shared<ModeSet>(pipeline::build(s));
      },
      py::arg("config"), py::arg("settings_json"), py::arg("log_callback") = py::none(),
      "The modes and their dynamics cubature, as ffbuild builds them.");

  m.def(
      "read_splats",
      [](const std::string& path, double scale) {
        require(scale > 0, "scale must be > 0 (the build's input_scale)");
        geometry::GaussianSplats g;
        {
          py::gil_scoped_release unlocked;
          g = geometry::read_splats(path);
        }
        py::dict d;
        d["centres"] = py::cast(Points(g.centres * scale));
        d["scales"] = py::cast(Points(g.scales * scale));
        d["rotations"] = py::cast(std::move(g.rotations));
        d["opacities"] = py::cast(std::move(g.opacity));
        return d;
      },
      py::arg("path"), py::arg("scale") = 1.0,
      "A 3DGS splat file's Gaussians as FreeForm reads them: centres and scales (standard deviations) times "
      "`scale`, unit quaternions (w, x, y, z), opacities in (0, 1).");
  m.def("write_mesh_input", &write_mesh_input, py::arg("path"), py::arg("vertices"), py::arg("faces"));
  m.def("write_point_cloud_input", &write_point_cloud_input, py::arg("path"), py::arg("points"), py::arg("normals"));
  m.def("write_splat_input", &write_splat_input, py::arg("path"), py::arg("centres"), py::arg("scales"),
        py::arg("rotations"), py::arg("opacities"), py::arg("colours"));
}

}  // namespace freeform::python
