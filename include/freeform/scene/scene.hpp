#pragma once
// Scenes (docs/scene.md): a JSON file, read strictly, that says which mode files to simulate,
// how (static or implicit Euler), with which boundary conditions, loads and outputs.
#include <optional>
#include <string>
#include <vector>

#include "freeform/core/settings_table.hpp"
#include "freeform/geometry/region.hpp"
#include "freeform/io/splat_preview.hpp"
#include "freeform/sim/error_estimate.hpp"
#include "freeform/sim/simulator.hpp"

namespace freeform::scene {

struct BoundaryCondition {
  enum class Kind { Held, Driven, Pull };
  Kind kind = Kind::Held;
  std::optional<geometry::Region> region;  ///< held, driven, pull on a region
  Points points;                           ///< pull on listed rest points
  std::optional<geometry::Region> farthest_from;  ///< pull on the point farthest from this region
  sim::RigidMotion motion;                 ///< driven
  Eigen::Vector3d force = Eigen::Vector3d::Zero();  ///< pull, total (N)
};

struct SceneObject {
  std::string modes;            ///< mode file (resolved against the scene's folder)
  long use_modes = -1;
  long cubature_points = 0;
  sim::CubatureMethod cubature = sim::CubatureMethod::Auto;  ///< sim::SimulatorOptions::cubature
  Eigen::Matrix3d rest_rotation = Eigen::Matrix3d::Identity();  ///< world = R x + t
  Eigen::Vector3d rest_translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d initial_velocity = Eigen::Vector3d::Zero();  ///< world frame
  std::vector<BoundaryCondition> boundary;
  std::string probes;           ///< text file of rest points, one "x y z" per line
  std::string surface;          ///< surface mesh to deform for output ("" = the mode file's input)
  bool contact = true;          ///< touches the other objects whose contact is on (dynamics)
};

/// A pose of a collider at a time (seconds; the load fraction in static scenes): world = R y + t.
struct Keyframe {
  double time = 0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

/// A rigid surface that moves by a prescribed motion: static at its first keyframe's pose (or
/// the identity), or keyframed: translation interpolated linearly and rotation by slerp between
/// keyframes, held before the first and after the last.
struct SceneCollider {
  std::string mesh;          ///< any format assimp reads (resolved against the scene's folder)
  double scale = 1;          ///< the mesh's lengths times this
  double friction = -1;      ///< Coulomb mu; -1: the scene's contact.friction
  std::vector<Keyframe> keyframes;
};

/// The pose of `collider` at `time` (world frame).
Eigen::Isometry3d collider_pose_at(const SceneCollider& collider, double time);

enum class MeshFormat { Obj, Ply, None };
enum class Integrator { ImplicitEuler, Static };

struct SceneOutput {
  std::string trajectory = "trajectory.h5";
  MeshFormat mesh_format = MeshFormat::Obj;
  bool vtu = true;
  bool points = true;               ///< deformed point cloud / splat file per frame, for such inputs
  bool skinning = false;            ///< the compact skinned output of such inputs (io/skinning_file.hpp)
  std::vector<long> png_frames;     ///< frames to preview (negative counts from the end)
  std::optional<io::SplatCamera> splat_camera;  ///< the splat previews' camera; none: one framing each object at rest
  long every = 1;                   ///< write geometry every this many frames
};

/// The a-posteriori error estimate of static answers (sim/error_estimate.hpp, docs/accuracy.md)
/// and the m it chooses.
struct SceneEstimate {
  bool enabled = false;      ///< estimate each object's error at the last load step (ffsim --estimate-error)
  double target_mse = 0;     ///< > 0: each object takes the fewest of its modes whose estimated normalized MSE meets it
  double target_max = 0;     ///< > 0: the same for the normalized max
  sim::ErrorEstimateSettings method;
  bool chooses_modes() const { return target_mse > 0 || target_max > 0; }
};

struct Scene {
  std::vector<SceneObject> objects;
  Eigen::Vector3d gravity = Eigen::Vector3d(0, -9.81, 0);
  bool is_static = false;
  double time_step = 1.0 / 60;
  long frames = 60;
  long load_steps = 10;
  struct Ground {
    Eigen::Vector3d normal = Eigen::Vector3d::UnitY();
    double offset = 0;
    double stiffness = 0;      ///< barrier stiffness kappa (N/m); 0: automatic
    double distance = 0;       ///< barrier distance dhat (m); 0: 1e-3 of each object's size
    double friction = 0;       ///< Coulomb coefficient mu
    double slip_velocity = 0;  ///< below it a contact sticks (m/s); 0: 1e-5 of each object's size per second
  };
  std::optional<Ground> ground;
  /// Contact with the colliders and between objects (docs/scene.md): barrier distance and
  /// stiffness (0: automatic, as the ground's), friction between objects (per pair where
  /// `pairs` gives one) and for colliders that give none, slip velocity.
  struct Contact {
    double distance = 0;
    double stiffness = 0;
    double friction = 0;
    double slip_velocity = 0;
    /// Coulomb mu between two objects (indices into objects) in place of `friction`.
    struct Pair {
      long a = 0, b = 0;
      double friction = 0;
    };
    std::vector<Pair> pairs;
  };
  Contact contact;
  std::vector<SceneCollider> colliders;
  sim::SolverSettings solver;
  SceneEstimate estimate;
  SceneOutput output;
  std::string source;  ///< the JSON text
  std::string folder;  ///< where relative paths start
};

/// The tables of the scene's settings (core/settings_table.hpp), as docs/scene.md lists them:
/// the top level with the ground and the solver, the objects, the output.
const std::vector<SettingField<Scene>>& scene_settings_table();
const std::vector<SettingField<Scene::Ground>>& ground_settings_table();
const std::vector<SettingField<SceneObject>>& object_settings_table();
const std::vector<SettingField<SceneOutput>>& output_settings_table();
const std::vector<SettingField<Scene::Contact>>& contact_settings_table();
const std::vector<SettingField<SceneCollider>>& collider_settings_table();
const std::vector<SettingField<SceneEstimate>>& estimate_settings_table();

/// Parses scene JSON; `folder` resolves relative paths. Errors name the field path.
Scene parse_scene(const std::string& json_text, const std::string& folder, const std::string& source_name);
Scene read_scene(const std::string& path);
/// Throws freeform::Error when the scene's estimate settings cannot hold: an estimate or a
/// target in a dynamic scene, a target beside an object's use_modes.
void check_estimate(const Scene& scene);

/// Reads a probe file (one "x y z" per line, '#' comments); errors name the line.
Points read_probe_file(const std::string& path);

struct RunSummary {
  long frames = 0;
  long steps = 0;
  double seconds = 0;            ///< simulation wall time (solver only)
  double newton_per_step = 0;
  long not_converged = 0;
  std::vector<std::string> failures;
};

/// Rest points to the world frame of the object (x -> R x + t).
Points to_world(const SceneObject& object, const Points& rest);
/// The output file of object i of `count` ("traj.h5" -> "traj_1.h5" when there are several).
std::string object_file_name(const std::string& file, size_t i, size_t count);
/// The point a "farthest_from" pull acts on: the mode file's quadrature point farthest from
/// `region` (the same point for the reduced and the FEM runs of a scene).
Points farthest_point(const modes::ModeSet& modes, const geometry::Region& region);

/// Object i's held and driven regions and pulls, put on `sim` (logged when `say`).
void apply_boundary(sim::Simulator& sim, const SceneObject& object, const modes::ModeSet& modes, size_t i, bool say);

/// Runs the scene and writes its outputs into `out_dir` (created if needed).
RunSummary run_scene(const Scene& scene, const std::string& out_dir);

}  // namespace freeform::scene

template <>
struct freeform::OptionNames<freeform::scene::MeshFormat> {
  using E = scene::MeshFormat;
  static constexpr std::array<std::pair<E, const char*>, 3> names{{{E::Obj, "obj"}, {E::Ply, "ply"}, {E::None, "none"}}};
};

template <>
struct freeform::OptionNames<freeform::scene::Integrator> {
  using E = scene::Integrator;
  static constexpr std::array<std::pair<E, const char*>, 2> names{{{E::ImplicitEuler, "implicit_euler"}, {E::Static, "static"}}};
};
