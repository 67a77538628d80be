// Scenes through the FEM reference (fem/fem_scene.hpp).
#include "freeform/fem/fem_scene.hpp"

#include "freeform/modes/build_modes.hpp"

#include <algorithm>
#include <filesystem>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/fem/fem_solver.hpp"
#include "freeform/geometry/triangle_mesh.hpp"
#include "freeform/io/mode_file.hpp"
#include "freeform/io/trajectory_file.hpp"

namespace freeform::fem {

const std::vector<SettingField<FemSceneSettings>>& fem_settings_table() {
  using S = FemSceneSettings;
  static const std::vector<SettingField<S>> table = {
      setting<S>("element_size", "--fem-size", [](S& s) -> auto& { return s.element_size; }, "0 = shortest side / 6",
                 positive_or_auto(), "tet edge length before quadratic elevation (m)"),
      setting<S>("tolerance", "--fem-tolerance", [](S& s) -> auto& { return s.tolerance; }, "1e-10", positive(),
                 "Newton stops when the largest node move is below tolerance x L"),
  };
  return table;
}

namespace fs = std::filesystem;

namespace {
/// Coordinates along `axis` where a region has an axis-aligned face (half-space with an axis
/// normal, box faces): the mesh puts node planes there so held material is held exactly.
void region_planes(const geometry::Region& r, int axis, std::vector<double>& out) {
  if (r.kind == geometry::Region::Kind::HalfSpace) {
    if (std::abs(std::abs(r.a(axis)) - 1.0) < 1e-12) out.push_back(r.scalar / r.a(axis));
  } else if (r.kind == geometry::Region::Kind::Box) {
    out.push_back(r.a(axis));
    out.push_back(r.b(axis));
  }
}
}  // namespace

TetMesh object_tet_mesh(const modes::ModeSet& modes, const scene::SceneObject& object, double element_size,
                        double* used_size) {
  const std::string& input = modes.settings.input;
  const bool is_box = modes::is_primitive(input);
  // the geometry is read once: the box's bounds, or the closed surface that is also meshed
  geometry::TriangleMesh surface;
  Eigen::Vector3d lo, hi;
  if (is_box) {
    const auto box = modes::make_solid(input)->bounds();
    lo = box.lo;
    hi = box.hi;
  } else {
    // the closed surface the reduced model integrated over (a closed input mesh or its alpha
    // wrap); mode files without one name a closed mesh
    if (modes.volume_boundary.F.rows() > 0) {
      surface = modes.volume_boundary;
    } else {
      surface = geometry::read_triangle_mesh(input);
      surface.V *= modes.settings.input_scale;
    }
    lo = surface.V.colwise().minCoeff().transpose();
    hi = surface.V.colwise().maxCoeff().transpose();
  }
  const Eigen::Vector3d size = hi - lo;
  const double h = element_size > 0 ? element_size : size.minCoeff() / 6.0;
  require(std::isfinite(h) && h > 0, "FEM reference: element_size must be positive (or 0 for automatic)");
  require(size.maxCoeff() / h < 2000, "FEM reference: element size " + std::to_string(h) +
                                          " m is too small for an object of " + std::to_string(size.maxCoeff()) + " m; raise element_size");
  if (used_size) *used_size = h;
  if (!is_box) return mesh_closed_surface(surface, h, h / 10.0);
  std::vector<double> planes[3];
  for (int k = 0; k < 3; ++k) {
    std::vector<double> req;
    for (const auto& bc : object.boundary)
      if (bc.region && bc.kind != scene::BoundaryCondition::Kind::Pull) region_planes(*bc.region, k, req);
    planes[k] = planes_with(lo(k), hi(k), h, req);
  }
  return structured_box_mesh(planes[0], planes[1], planes[2]);
}

FemRunSummary run_scene_fem(const scene::Scene& scene, const std::string& out_dir, const FemSceneSettings& settings) {
  auto log = logger();
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  require(fs::is_directory(out_dir), "cannot create output directory '" + out_dir + "'; check -o");
  require(!scene.ground, "the FEM reference does not model ground contact; remove \"ground\" from the scene to compare");
  struct Run {
    std::unique_ptr<FemSolver> solver;
    std::unique_ptr<io::TrajectoryWriter> writer;
    const scene::SceneObject* spec = nullptr;
    Points probes;
  };
  std::vector<Run> runs(scene.objects.size());
  FemRunSummary summary;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const scene::SceneObject& o = scene.objects[i];
    const modes::ModeSet ms = io::read_mode_file(o.modes);
    Stopwatch mesh_clock;
    const TetMesh linear = object_tet_mesh(ms, o, settings.element_size, &summary.element_size);
    QuadraticTetMesh mesh = elevate_to_quadratic(linear);
    summary.mesh_seconds += mesh_clock.seconds();
    FemOptions opt;
    opt.is_static = scene.is_static;
    opt.time_step = scene.time_step;
    opt.gravity = o.rest_rotation.transpose() * scene.gravity;
    opt.initial_velocity = o.rest_rotation.transpose() * o.initial_velocity;
    opt.tolerance = settings.tolerance;
    opt.max_iterations = std::max(50, scene.solver.max_iterations);
    opt.watchdog = scene.solver.watchdog;
    summary.nodes += mesh.nodes.rows();
    summary.elements += mesh.elements.rows();
    Run& run = runs[i];
    run.spec = &o;
    run.solver = std::make_unique<FemSolver>(std::move(mesh), ms.settings.material, ms.settings.material_overrides, opt);
    for (size_t b = 0; b < o.boundary.size(); ++b) {
      const scene::BoundaryCondition& bc = o.boundary[b];
      const std::string where = "objects[" + std::to_string(i) + "].boundary[" + std::to_string(b) + "]";
      if (bc.kind == scene::BoundaryCondition::Kind::Held) {
        log->info("{}: FEM holds {} nodes in {}", where, run.solver->add_held(*bc.region), bc.region->describe());
      } else if (bc.kind == scene::BoundaryCondition::Kind::Driven) {
        log->info("{}: FEM drives {} nodes in {}", where, run.solver->add_driven(*bc.region, bc.motion), bc.region->describe());
      } else if (bc.region) {
        run.solver->add_pull(*bc.region, bc.force);
      } else if (bc.points.rows() > 0) {
        run.solver->add_pull(bc.points, bc.force);
      } else {
        run.solver->add_pull(scene::farthest_point(ms, *bc.farthest_from), bc.force);
      }
    }
    summary.free_dofs += run.solver->free_dofs();
    run.probes = o.probes.empty() ? Points(0, 3) : scene::read_probe_file(o.probes);
    const std::string traj =
        (fs::path(out_dir) / scene::object_file_name(scene.output.trajectory, i, scene.objects.size())).string();
    run.writer = std::make_unique<io::TrajectoryWriter>(traj, 0, scene::to_world(o, run.probes), scene.source, "fem");
    log->info("objects[{}]: FEM of {}: {} quadratic tets, {} nodes, {} free dofs (mesh {:.2f} s), trajectory {}", i,
              ms.settings.input, run.solver->mesh().elements.rows(), run.solver->mesh().nodes.rows(),
              run.solver->free_dofs(), mesh_clock.seconds(), traj);
  }
  auto emit = [&](Run& run, double time, const FemStepReport* r) {
    io::FrameRecord fr;
    fr.time = time;
    fr.z = VectorX(0);
    fr.elastic_energy = r ? r->elastic_energy : 0.0;
    fr.kinetic_energy = r ? r->kinetic_energy : 0.0;
    fr.total_energy = r ? r->energy : 0.0;
    fr.newton_iterations = r ? r->iterations : 0;
    fr.gradient_norm = r ? r->last_move : 0.0;
    fr.converged = r ? r->converged : true;
    fr.probes = scene::to_world(*run.spec, run.solver->positions(run.probes));
    run.writer->append(fr);
  };
  for (auto& run : runs) emit(run, 0.0, nullptr);
  const long steps = scene.is_static ? scene.load_steps : scene.frames;
  long iterations = 0;
  for (long f = 1; f <= steps; ++f)
    for (size_t i = 0; i < runs.size(); ++i) {
      Stopwatch clock;
      const FemStepReport r = scene.is_static ? runs[i].solver->solve_static(double(f) / double(steps)) : runs[i].solver->step();
      summary.run.seconds += clock.seconds();
      iterations += r.iterations;
      ++summary.run.steps;
      if (!r.converged) {
        ++summary.run.not_converged;
        const std::string msg = "objects[" + std::to_string(i) + "] FEM " + (scene.is_static ? "load step " : "step ") +
                                std::to_string(f) + ": " + r.message;
        summary.run.failures.push_back(msg);
        log->error("{}", msg);
      }
      emit(runs[i], scene.is_static ? double(f) / double(steps) : runs[i].solver->time(), &r);
      if (f == steps || f % std::max<long>(1, steps / 10) == 0)
        log->info("FEM frame {}/{}: {} Newton iterations ({} projected, {} sub-steps), last move {:.2e} m, elastic {:.6g} J{}",
                  f, steps, r.iterations, r.projected, r.substeps, r.last_move, r.elastic_energy,
                  r.converged ? "" : " NOT CONVERGED");
    }
  summary.run.frames = steps + 1;
  summary.run.newton_per_step = summary.run.steps ? double(iterations) / double(summary.run.steps) : 0.0;
  return summary;
}

}  // namespace freeform::fem
