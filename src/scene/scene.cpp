// Scenes (scene/scene.hpp): the scene JSON read into settings with every error naming its JSON
// path, and ffsim's run loop over the objects with its outputs. It is one unit: the reader's
// checks and the run loop share the scene's resolved settings and its messages.
#include "freeform/scene/scene.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/geometry/input_geometry.hpp"
#include "freeform/geometry/triangle_mesh.hpp"
#include "freeform/formats/ply_file.hpp"
#include "freeform/io/mode_file.hpp"
#include "freeform/modes/build_modes.hpp"
#include "freeform/scene/object_estimates.hpp"
#include "freeform/io/skinning_file.hpp"
#include "freeform/io/splat_preview.hpp"
#include "freeform/io/surface_output.hpp"
#include "freeform/io/trajectory_file.hpp"
#include "freeform/sim/world.hpp"
#include "io/json_reader.hpp"

namespace freeform::scene {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
constexpr double deg = M_PI / 180.0;

Eigen::Matrix3d parse_rotation(io::JsonObject o) {
  const Eigen::Vector3d axis = o.vec3("axis");
  require(axis.norm() > 0, o.where("axis") + " must be nonzero");
  const double angle = o.number("angle_deg", 0.0) * deg;
  o.finish();
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

/// output.splat_camera: {"position", "target", "up", "fov", "size"}.
io::SplatCamera parse_splat_camera(io::JsonObject o) {
  io::SplatCamera c;
  c.position = o.vec3("position");
  c.target = o.vec3("target");
  c.up = o.vec3("up", Eigen::Vector3d::UnitY());
  c.fov_y_degrees = o.number("fov", c.fov_y_degrees);
  require(c.fov_y_degrees > 0 && c.fov_y_degrees < 180, o.where("fov") + " must be between 0 and 180 degrees");
  require((c.target - c.position).norm() > 0, o.where("target") + " must differ from its position");
  require((c.target - c.position).normalized().cross(c.up).norm() > 1e-6, o.where("up") + " must not lie along the view");
  if (o.has("size")) {
    const auto& v = o.raw("size");
    require(v.is_array() && v.size() == 2 && v[0].is_number_integer() && v[1].is_number_integer() && v[0].get<long>() > 0 &&
                v[1].get<long>() > 0 && v[0].get<long>() <= 8192 && v[1].get<long>() <= 8192,
            o.where("size") + " must be [width, height], two integers from 1 to 8192");
    c.width = int(v[0].get<long>());
    c.height = int(v[1].get<long>());
  }
  o.finish();
  return c;
}

std::string resolve(const std::string& folder, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute()) return path;
  return (fs::path(folder) / path).string();
}

BoundaryCondition parse_boundary(io::JsonObject o, bool is_static) {
  BoundaryCondition bc;
  const std::string type = o.string("type", "");
  if (type == "held") {
    bc.kind = BoundaryCondition::Kind::Held;
    bc.region = io::parse_region(o.object("region"));
  } else if (type == "driven") {
    bc.kind = BoundaryCondition::Kind::Driven;
    bc.region = io::parse_region(o.object("region"));
    if (o.has("rotation")) {
      io::JsonObject r = o.object("rotation");
      bc.motion.axis = r.vec3("axis");
      require(bc.motion.axis.norm() > 0, r.where("axis") + " must be nonzero");
      bc.motion.center = r.vec3("center", Eigen::Vector3d::Zero());
      bc.motion.angle = r.number("angle_deg", 0.0) * deg;
      bc.motion.angular_rate = r.number("rate_deg_per_s", 0.0) * deg;
      if (is_static) require(!r.has("rate_deg_per_s"), r.where("rate_deg_per_s") + " is for dynamic scenes; use angle_deg");
      else require(!r.has("angle_deg"), r.where("angle_deg") + " is for static scenes; use rate_deg_per_s");
      r.finish();
    }
    if (o.has("translation")) {
      io::JsonObject t = o.object("translation");
      bc.motion.offset = t.vec3("offset", Eigen::Vector3d::Zero());
      bc.motion.velocity = t.vec3("velocity", Eigen::Vector3d::Zero());
      t.finish();
    }
  } else if (type == "pull") {
    bc.kind = BoundaryCondition::Kind::Pull;
    bc.force = o.vec3("force");
    int targets = 0;
    if (o.has("region")) { bc.region = io::parse_region(o.object("region")); ++targets; }
    if (o.has("farthest_from")) { bc.farthest_from = io::parse_region(o.object("farthest_from")); ++targets; }
    if (o.has("points")) {
      const auto& list = o.raw("points");
      require(list.is_array() && !list.empty(), o.where("points") + " must be a non-empty array of [x, y, z]");
      bc.points.resize(long(list.size()), 3);
      for (size_t i = 0; i < list.size(); ++i) {
        require(list[i].is_array() && list[i].size() == 3, o.where("points") + "[" + std::to_string(i) + "] must be [x, y, z]");
        for (int d = 0; d < 3; ++d) {
          require(list[i][size_t(d)].is_number(), o.where("points") + "[" + std::to_string(i) + "] must hold numbers");
          bc.points(long(i), d) = list[i][size_t(d)].get<double>();
        }
      }
      ++targets;
    }
    require(targets == 1, o.where() + ": a pull needs exactly one of region, points, farthest_from");
  } else {
    throw Error(o.where("type") + " must be \"held\", \"driven\" or \"pull\" (got \"" + type + "\")");
  }
  o.finish();
  return bc;
}
}  // namespace

const std::vector<SettingField<Scene>>& scene_settings_table() {
  using S = Scene;
  static const std::vector<SettingField<S>> table = {
      custom_setting<S>("integrator", "", "`implicit_euler` or `static`", "implicit_euler",
                        "dynamics, or static equilibrium with load stepping"),
      setting<S>("time_step", "", [](S& s) -> auto& { return s.time_step; }, "1/60", positive(), "h (s), dynamics"),
      setting<S>("frames", "", [](S& s) -> auto& { return s.frames; }, "60", between(1, 1e7),
                 "number of time steps (or give `duration`)"),
      custom_setting<S>("duration", "", "number > 0", "", "simulated time (s): frames = duration / h rounded up"),
      setting<S>("load_steps", "", [](S& s) -> auto& { return s.load_steps; }, "10", at_least(1),
                 "static: loads applied in this many equal increments (one frame each)"),
      setting<S>("gravity", "", [](S& s) -> auto& { return s.gravity; }, "[0, -9.81, 0]", any_value(), "world frame (m/s^2)"),
      custom_setting<S>("ground", "", "object", "none",
                        "plane {x : n.x >= offset} in the world frame, in contact with each object's surface vertices (at most about "
                        "4000; the quadrature points when the mode file has no surface) by a barrier no sample crosses, with Coulomb "
                        "friction (docs/simulation.md, \"Ground contact\")"),
      custom_setting<S>("contact", "", "object", "see below",
                        "contact with the colliders and between objects: barrier distance, stiffness, friction"),
      custom_setting<S>("colliders", "", "array", "[]",
                        "rigid surfaces (meshes) that stay put or move by keyframes; every object is in contact with every "
                        "collider (docs/simulation.md, \"Colliders\")"),
      custom_setting<S>("solver", "", "object", "see below", "the Newton solver's settings"),
      custom_setting<S>("objects", "", "array", "required",
                        "the objects; they touch the ground, the colliders and, in dynamics, each other (`objects[].contact`)"),
      custom_setting<S>("estimate", "", "object", "see below", "an error estimate without a reference, and the m it chooses"),
      custom_setting<S>("output", "", "object", "see below", "what is written"),
  };
  return table;
}

const std::vector<SettingField<Scene::Ground>>& ground_settings_table() {
  using S = Scene::Ground;
  static const std::vector<SettingField<S>> table = {
      setting<S>("ground.normal", "", [](S& s) -> auto& { return s.normal; }, "[0, 1, 0]", any_value(), "the plane's normal n (nonzero)"),
      setting<S>("ground.offset", "", [](S& s) -> auto& { return s.offset; }, "0", any_value(), "the ground is {x : n.x >= offset}"),
      setting<S>("ground.stiffness", "", [](S& s) -> auto& { return s.stiffness; }, "0", at_least(0),
                 "barrier stiffness kappa (N/m, over all samples); 0 = automatic: a tenth of the samples carry the object's weight at half the distance"),
      setting<S>("ground.distance", "", [](S& s) -> auto& { return s.distance; }, "0", at_least(0),
                 "barrier distance dhat (m): gaps below it are pushed apart; 0 = automatic: 1e-3 L"),
      setting<S>("ground.friction", "", [](S& s) -> auto& { return s.friction; }, "0", at_least(0),
                 "Coulomb coefficient mu (static and sliding)"),
      setting<S>("ground.slip_velocity", "", [](S& s) -> auto& { return s.slip_velocity; }, "0", at_least(0),
                 "tangential speed below which a contact counts as sticking (m/s); 0 = automatic: 1e-5 L per second"),
  };
  return table;
}

const std::vector<SettingField<Scene::Contact>>& contact_settings_table() {
  using S = Scene::Contact;
  static const std::vector<SettingField<S>> table = {
      setting<S>("contact.distance", "", [](S& s) -> auto& { return s.distance; }, "0", at_least(0),
                 "barrier distance dhat (m) to the colliders and between objects; 0 = automatic: 1e-3 L of each object (of the smaller of two)"),
      setting<S>("contact.stiffness", "", [](S& s) -> auto& { return s.stiffness; }, "0", at_least(0),
                 "barrier stiffness kappa (N/m); 0 = automatic, as the ground's"),
      setting<S>("contact.friction", "", [](S& s) -> auto& { return s.friction; }, "0", at_least(0),
                 "Coulomb mu between objects, and of the colliders that give none"),
      setting<S>("contact.slip_velocity", "", [](S& s) -> auto& { return s.slip_velocity; }, "0", at_least(0),
                 "relative tangential speed below which a contact sticks (m/s); 0 = automatic: 1e-5 L per second"),
      custom_setting<S>("contact.pairs", "", "array", "[]",
                        "`{\"objects\": [i, j], \"friction\": mu}`: Coulomb mu (>= 0) between objects[i] and objects[j] "
                        "in place of contact.friction (dynamics; both objects' contact on)"),
  };
  return table;
}

const std::vector<SettingField<SceneCollider>>& collider_settings_table() {
  using S = SceneCollider;
  static const std::vector<SettingField<S>> table = {
      setting<S>("colliders[].mesh", "", [](S& s) -> auto& { return s.mesh; }, "required", any_value(),
                 "the collider's surface: any mesh assimp reads, open or closed (a closed one must not hold an object)"),
      setting<S>("colliders[].scale", "", [](S& s) -> auto& { return s.scale; }, "1", positive(), "the mesh's lengths times this"),
      setting<S>("colliders[].friction", "", [](S& s) -> auto& { return s.friction; }, "contact.friction", at_least(-1),
                 "Coulomb mu against this collider"),
      custom_setting<S>("colliders[].keyframes", "", "array", "[] (static)",
                        "`{\"time\": t, \"translation\": [3], \"rotation\": {\"axis\": [3], \"angle_deg\": a}}`, times "
                        "increasing (the load fraction in static scenes): world = R y + t, translation linear and rotation by "
                        "slerp between them, held outside"),
  };
  return table;
}

Eigen::Isometry3d collider_pose_at(const SceneCollider& c, double time) {
  auto pose_of = [](const Keyframe& k) {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.linear() = k.rotation;
    p.translation() = k.translation;
    return p;
  };
  if (c.keyframes.empty()) return Eigen::Isometry3d::Identity();
  if (time <= c.keyframes.front().time) return pose_of(c.keyframes.front());
  for (size_t k = 1; k < c.keyframes.size(); ++k)
    if (time <= c.keyframes[k].time) {
      const Keyframe &a = c.keyframes[k - 1], &b = c.keyframes[k];
      return sim::interpolate_pose(pose_of(a), pose_of(b), (time - a.time) / (b.time - a.time));
    }
  return pose_of(c.keyframes.back());
}

const std::vector<SettingField<SceneObject>>& object_settings_table() {
  using S = SceneObject;
  static const std::vector<SettingField<S>> table = {
      setting<S>("objects[].modes", "", [](S& s) -> auto& { return s.modes; }, "required", any_value(), "mode file from ffbuild"),
      setting<S>("objects[].use_modes", "", [](S& s) -> auto& { return s.use_modes; }, "-1 (all)", at_least(-1),
                 "simulate with the first m' eigenmodes only: one build serves several speed/accuracy trade-offs"),
      setting<S>("objects[].cubature", "", [](S& s) -> auto& { return s.cubature; }, "auto", any_value(),
                 "elastic-energy cubature: `auto` (`fitted` for dynamics -- `full` when the fitted rule misses over a fifth of fresh "
                 "poses' forces, with a warning -- `full` for static), `fitted` (NNLS-fitted points and weights, An et al. 2008), "
                 "`grid` (the quadrature grid coarsened), `full` (the quadrature); docs/simulation.md"),
      setting<S>("objects[].cubature_points", "", [](S& s) -> auto& { return s.cubature_points; }, "0", at_least(0),
                 "fitted: at most this many points (0 = 40 per handle; the fit stops earlier at its tolerance); grid: the wanted size "
                 "(0 = coarsened 3x per axis); a count >= the quadrature's is the full quadrature"),
      custom_setting<S>("objects[].rest_transform", "", "object", "identity",
                        "`translation` [3] and `rotation` {axis, angle_deg}: world = R x + t. Regions of the boundary conditions are in "
                        "the object's own (mode file) coordinates"),
      setting<S>("objects[].initial_velocity", "", [](S& s) -> auto& { return s.initial_velocity; }, "[0, 0, 0]", any_value(),
                 "world frame (m/s), the best fit of a uniform velocity in the reduced space"),
      custom_setting<S>("objects[].boundary", "", "array", "[]", "held / driven / pull, below"),
      setting<S>("objects[].probes", "", [](S& s) -> auto& { return s.probes; }, "none", any_value(),
                 "text file, one `x y z` rest position per line (`#` comments); their world positions per frame go to `/probes/positions`"),
      setting<S>("objects[].surface", "", [](S& s) -> auto& { return s.surface; }, "the mode file's input", any_value(),
                 "mesh to deform for output (a box primitive gets a triangulated box); its vertices and triangles are also the "
                 "object's contact surface"),
      setting<S>("objects[].contact", "", [](S& s) -> auto& { return s.contact; }, "true", any_value(),
                 "dynamics: touches every other object whose contact is on, all solved together (docs/simulation.md, \"Objects "
                 "in contact\"); false: passes through them. Static scenes solve each object alone"),
  };
  return table;
}

const std::vector<SettingField<SceneEstimate>>& estimate_settings_table() {
  using S = SceneEstimate;
  static const std::vector<SettingField<S>> table = {
      setting<S>("estimate.enabled", "", [](S& s) -> auto& { return s.enabled; }, "false", any_value(),
                 "static scenes: estimate each object's error at the last load step without a reference (`ffsim --estimate-error`): "
                 "the answer of a space of more modes reached from the reduced one (docs/accuracy.md, \"Error estimates\"); "
                 "printed and written to `/frames/error_estimate`"),
      setting<S>("estimate.target_mse", "", [](S& s) -> auto& { return s.target_mse; }, "0", at_least(0),
                 "> 0: each object uses the fewest of its mode file's modes (4, 6, 8, 12, 16, 24, 32, ... and all) whose estimated "
                 "normalized MSE (at the probes, else over the body) meets it; refused when all of them do not"),
      setting<S>("estimate.target_max", "", [](S& s) -> auto& { return s.target_max; }, "0", at_least(0),
                 "> 0: the same for the estimated normalized max"),
      setting<S>("estimate.modes_factor", "", [](S& s) -> auto& { return s.method.modes_factor; }, "4", between(1, 100),
                 "the enlarged space has ceil(factor m) modes (at most the kernels)"),
      setting<S>("estimate.kernel_refinement", "", [](S& s) -> auto& { return s.method.kernel_refinement; }, "2", between(1, 4),
                 "> 1: the modes beyond m come from kernels this much finer on the same quadrature, so the estimate sees the "
                 "kernel spacing's error too; 1: the next modes of the same kernels"),
      setting<S>("estimate.tolerance", "", [](S& s) -> auto& { return s.method.tolerance; }, "5e-6", between(1e-12, 0.1),
                 "the enlarged space's Newton stops when a step moves no point more than this times L"),
  };
  return table;
}

const std::vector<SettingField<SceneOutput>>& output_settings_table() {
  using S = SceneOutput;
  static const std::vector<SettingField<S>> table = {
      setting<S>("output.trajectory", "", [](S& s) -> auto& { return s.trajectory; }, "trajectory.h5", any_value(),
                 "the HDF5 trajectory (docs/formats.md); with several objects, `trajectory_<i>.h5`"),
      setting<S>("output.mesh_format", "", [](S& s) -> auto& { return s.mesh_format; }, "obj", any_value(),
                 "deformed surface per frame in `meshes/`"),
      setting<S>("output.vtu", "", [](S& s) -> auto& { return s.vtu; }, "true", any_value(),
                 "VTU per frame in `vtu/` and a PVD collection `object.pvd` for ParaView"),
      setting<S>("output.points", "", [](S& s) -> auto& { return s.points; }, "true", any_value(),
                 "for point-cloud and splat inputs: the deformed points / splats per frame in `points/` or `splats/`, in the input's "
                 "own layout (docs/formats.md)"),
      setting<S>("output.skinning", "", [](S& s) -> auto& { return s.skinning; }, "false", any_value(),
                 "for point-cloud and splat inputs: `object_skinning.h5`, the object's points with their handle weights and "
                 "gradients once, which with the trajectory's `/frames/z` deform every point (docs/formats.md); "
                 "set `points` false to write only this"),
      setting<S>("output.every", "", [](S& s) -> auto& { return s.every; }, "1", at_least(1),
                 "write geometry every this many frames (the trajectory has every frame)"),
      custom_setting<S>("output.png_frames", "", "array of integers", "[]",
                        "frames to preview as PNG (rest in grey, deformed in blue; splat inputs also drawn as splats); negative counts from the end"),
      custom_setting<S>("output.splat_camera", "", "object", "framing",
                        "camera of the splat previews: {\"position\": [x, y, z], \"target\": [x, y, z], \"up\" ([0, 1, 0]), "
                        "\"fov\" (vertical, degrees, 40), \"size\" ([800, 600] pixels)}; default: one that frames the object at rest"),
  };
  return table;
}

void check_estimate(const Scene& s) {
  if (!s.estimate.enabled && !s.estimate.chooses_modes()) return;
  require(s.is_static, std::string(s.estimate.enabled ? "estimate.enabled" : "estimate.target_mse / target_max") +
                           " works on static scenes (\"integrator\": \"static\"): a time step's error is not estimated");
  for (size_t i = 0; i < s.objects.size(); ++i)
    require(!(s.estimate.chooses_modes() && s.objects[i].use_modes > 0),
            "objects[" + std::to_string(i) + "].use_modes and estimate.target_mse / target_max both choose m; give one of them");
}

Scene parse_scene(const std::string& text, const std::string& folder, const std::string& source_name) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {  // parse errors, and numbers out of range
    throw Error("scene '" + source_name + "' is not valid JSON: " + e.what());
  }
  Scene s;
  s.source = text;
  s.folder = folder;
  try {
    io::JsonObject root(doc, "");
    s.is_static = root.has("integrator") && parse_option<Integrator>(root.string("integrator", ""), "integrator") == Integrator::Static;
    require(!(root.has("frames") && root.has("duration")), "give frames or duration, not both");
    io::read_settings(root, scene_settings_table(), "", s);
    if (root.has("duration")) {
      const double d = root.number("duration");
      require(std::isfinite(d) && d > 0, "duration must be positive");
      s.frames = long(std::ceil(d / s.time_step - 1e-9));
      require(s.frames <= 10000000, "duration / time_step must be at most 1e7 steps");
    }
    if (root.has("ground")) {
      io::JsonObject g = root.object("ground");
      Scene::Ground ground;
      io::read_settings(g, ground_settings_table(), "ground.", ground);
      require(ground.normal.norm() > 0, g.where("normal") + " must be nonzero");
      g.finish();
      s.ground = ground;
    }
    if (root.has("contact")) {
      io::JsonObject c = root.object("contact");
      io::read_settings(c, contact_settings_table(), "contact.", s.contact);
      if (c.has("pairs")) {
        const auto& list = c.raw("pairs");
        require(list.is_array(), c.where("pairs") + " must be an array of {\"objects\": [i, j], \"friction\": mu}");
        for (size_t k = 0; k < list.size(); ++k) {
          io::JsonObject pair(list[k], c.where("pairs") + "[" + std::to_string(k) + "]");
          require(pair.has("objects") && pair.raw("objects").is_array() && pair.raw("objects").size() == 2 &&
                      pair.raw("objects")[0].is_number_integer() && pair.raw("objects")[1].is_number_integer(),
                  pair.where("objects") + " must be two object indices [i, j]");
          Scene::Contact::Pair p;
          p.a = pair.raw("objects")[0].get<long>();
          p.b = pair.raw("objects")[1].get<long>();
          p.friction = pair.number("friction");
          require(std::isfinite(p.friction) && p.friction >= 0, pair.where("friction") + " must be a number >= 0");
          pair.finish();
          s.contact.pairs.push_back(p);
        }
      }
      c.finish();
    }
    if (root.has("colliders")) {
      const auto& list = root.raw("colliders");
      require(list.is_array(), "colliders must be an array");
      for (size_t i = 0; i < list.size(); ++i) {
        io::JsonObject c(list[i], "colliders[" + std::to_string(i) + "]");
        SceneCollider collider;
        io::read_settings(c, collider_settings_table(), "colliders[].", collider);
        require(!collider.mesh.empty(), c.where("mesh") + " is required (the collider's surface mesh)");
        collider.mesh = resolve(folder, collider.mesh);
        if (c.has("keyframes")) {
          const auto& keys = c.raw("keyframes");
          require(keys.is_array(), c.where("keyframes") + " must be an array");
          for (size_t k = 0; k < keys.size(); ++k) {
            io::JsonObject kf(keys[k], c.where("keyframes") + "[" + std::to_string(k) + "]");
            Keyframe key;
            key.time = kf.number("time");
            require(std::isfinite(key.time), kf.where("time") + " must be finite");
            require(collider.keyframes.empty() || key.time > collider.keyframes.back().time,
                    kf.where("time") + " must be later than the keyframe before");
            key.translation = kf.vec3("translation", Eigen::Vector3d::Zero());
            if (kf.has("rotation")) key.rotation = parse_rotation(kf.object("rotation"));
            kf.finish();
            collider.keyframes.push_back(key);
          }
        }
        c.finish();
        s.colliders.push_back(collider);
      }
    }
    if (root.has("solver")) {
      io::JsonObject o = root.object("solver");
      io::read_settings(o, sim::solver_settings_table(), "solver.", s.solver);
      o.finish();
    }
    if (root.has("estimate")) {
      io::JsonObject o = root.object("estimate");
      io::read_settings(o, estimate_settings_table(), "estimate.", s.estimate);
      o.finish();
    }
    if (root.has("output")) {
      io::JsonObject o = root.object("output");
      io::read_settings(o, output_settings_table(), "output.", s.output);
      if (o.has("png_frames")) {
        const auto& list = o.raw("png_frames");
        require(list.is_array(), o.where("png_frames") + " must be an array of frame numbers");
        for (size_t i = 0; i < list.size(); ++i) {
          require(list[i].is_number_integer(), o.where("png_frames") + "[" + std::to_string(i) + "] must be an integer");
          s.output.png_frames.push_back(list[i].get<long>());
        }
      }
      if (o.has("splat_camera")) s.output.splat_camera = parse_splat_camera(o.object("splat_camera"));
      o.finish();
    }
    require(root.has("objects"), "objects is required (an array of objects to simulate)");
    const auto& objects = root.raw("objects");
    require(objects.is_array() && !objects.empty(), "objects must be a non-empty array");
    for (size_t i = 0; i < objects.size(); ++i) {
      io::JsonObject o(objects[i], "objects[" + std::to_string(i) + "]");
      SceneObject obj;
      io::read_settings(o, object_settings_table(), "objects[].", obj);
      require(!obj.modes.empty(), o.where("modes") + " is required (the mode file built by ffbuild)");
      require(obj.use_modes != 0, o.where("use_modes") + " must be at least 1 (or -1 for all)");
      obj.modes = resolve(folder, obj.modes);
      obj.probes = resolve(folder, obj.probes);
      obj.surface = resolve(folder, obj.surface);
      if (o.has("rest_transform")) {
        io::JsonObject t = o.object("rest_transform");
        obj.rest_translation = t.vec3("translation", Eigen::Vector3d::Zero());
        if (t.has("rotation")) obj.rest_rotation = parse_rotation(t.object("rotation"));
        t.finish();
      }
      if (o.has("boundary")) {
        const auto& list = o.raw("boundary");
        require(list.is_array(), o.where("boundary") + " must be an array");
        for (size_t b = 0; b < list.size(); ++b)
          obj.boundary.push_back(parse_boundary(io::JsonObject(list[b], o.where("boundary") + "[" + std::to_string(b) + "]"), s.is_static));
      }
      o.finish();
      s.objects.push_back(obj);
    }
    check_estimate(s);
    const long n = long(s.objects.size());
    for (size_t k = 0; k < s.contact.pairs.size(); ++k) {
      const Scene::Contact::Pair& p = s.contact.pairs[k];
      const std::string where = "contact.pairs[" + std::to_string(k) + "]";
      require(p.a >= 0 && p.b >= 0 && p.a < n && p.b < n && p.a != p.b,
              where + ".objects [" + std::to_string(p.a) + ", " + std::to_string(p.b) + "] must name two different objects, 0 to " +
                  std::to_string(n - 1));
      for (long i : {p.a, p.b})
        require(s.objects[size_t(i)].contact, where + ": objects[" + std::to_string(i) +
                                                  "].contact is false, so it touches no other object; set it true or drop the pair");
    }
    root.finish();
  } catch (const Error& e) {
    throw Error("scene '" + source_name + "': " + e.what());
  } catch (const json::exception& e) {
    throw Error("scene '" + source_name + "': " + e.what());
  }
  return s;
}

Scene read_scene(const std::string& path) {
  std::ifstream in(path);
  require(fs::exists(path), "scene file '" + path + "' does not exist");
  require(in.good(), "cannot open scene file '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  const fs::path p(path);
  return parse_scene(text.str(), p.has_parent_path() ? p.parent_path().string() : ".", path);
}

Points read_probe_file(const std::string& path) {
  std::ifstream in(path);
  require(in.good(), "cannot open probe file '" + path + "'");
  std::vector<Eigen::Vector3d> pts;
  std::string line;
  long number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    Eigen::Vector3d p;
    if (!(ls >> std::ws) || ls.eof()) continue;
    require(bool(ls >> p.x() >> p.y() >> p.z()) && p.allFinite(),
            "probe file '" + path + "' line " + std::to_string(number) + ": expected three finite numbers x y z");
    std::string extra;
    require(!(ls >> extra), "probe file '" + path + "' line " + std::to_string(number) + ": more than three numbers");
    pts.push_back(p);
  }
  Points out(long(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) out.row(long(i)) = pts[i].transpose();
  return out;
}

namespace {
struct ObjectRun {
  std::unique_ptr<sim::Simulator> sim;
  const SceneObject* spec = nullptr;
  sim::SkinnedPoints probes, surface;
  geometry::TriangleMesh rest_surface;
  bool has_surface = false;
  geometry::InputGeometry cloud;      ///< a point cloud or splat input, when its points are output
  sim::WeightedPoints cloud_points;   ///< the object's points, with gradients for splats and for normals
  std::vector<int> object_points;     ///< the input points cloud_points skins (empty: all of them)
  formats::PlyFile splat_frame;       ///< splats: the file written each frame, rewritten in place
  bool has_cloud = false;
  std::unique_ptr<io::TrajectoryWriter> writer;
  std::vector<std::pair<double, std::string>> pvd;
  std::vector<std::pair<long, geometry::TriangleMesh>> previews;
  std::vector<std::pair<long, geometry::GaussianSplats>> splat_previews;  ///< splat inputs: the deformed splats of the preview frames
  std::string name;
  std::vector<int> colliders;  ///< the simulator's id of each scene collider
  Eigen::Isometry3d frame = Eigen::Isometry3d::Identity();  ///< the object's rest frame: world = frame * X
  long world_index = -1;       ///< its index in the world of objects in contact (-1: stepped alone)
  geometry::TriangleMesh contact_surface;  ///< rest frame: its vertices touch the other objects
  std::unique_ptr<ObjectEstimates> estimates;  ///< when the scene estimates errors
  std::optional<sim::ErrorEstimate> estimate;  ///< of the last load step's answer
};

/// A scene collider's mesh, read once, and what is written of it.
struct ColliderRun {
  geometry::TriangleMesh mesh;  ///< own frame, scaled
  std::string name;             ///< "colliders[k] (file)"
  std::vector<std::pair<double, std::string>> pvd;
};

geometry::TriangleMesh posed(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& pose) {
  geometry::TriangleMesh out = mesh;
  for (long v = 0; v < out.V.rows(); ++v) out.V.row(v) = (pose * Eigen::Vector3d(mesh.V.row(v).transpose())).transpose();
  return out;
}
}  // namespace

Points to_world(const SceneObject& o, const Points& x) {
  Points w = x * o.rest_rotation.transpose();
  w.rowwise() += o.rest_translation.transpose();
  return w;
}

std::string object_file_name(const std::string& file, size_t i, size_t count) {
  if (count == 1) return file;
  const fs::path p(file);
  return (p.parent_path() / (p.stem().string() + "_" + std::to_string(i) + p.extension().string())).string();
}

Points farthest_point(const modes::ModeSet& modes, const geometry::Region& region) {
  long best = 0;
  double best_d = -1;
  for (long q = 0; q < modes.quadrature.size(); ++q) {
    const double d = region.distance(modes.quadrature.points.row(q).transpose());
    if (d > best_d) {  // ties keep the lowest index, so every solver picks the same point
      best_d = d;
      best = q;
    }
  }
  return modes.quadrature.points.row(best);
}

namespace {
/// The input point of the object's k-th skinned point.
long input_point(const ObjectRun& run, long k) { return run.object_points.empty() ? k : run.object_points[size_t(k)]; }

/// Whether a splat input's Gaussians outside the object can keep their rows as read: the
/// object's frame is the world's and the file's lengths are the scene's.
bool rest_is_the_file(const ObjectRun& run) {
  return run.spec->rest_rotation == Eigen::Matrix3d::Identity() && run.spec->rest_translation.isZero() &&
         run.cloud.splats.length_scale == 1.0;
}

/// Every input point in the world now: the object's skinned, the others (outside the crop,
/// floaters) as they are at rest.
Points cloud_positions(const ObjectRun& run) {
  const Points moved = run.cloud_points.positions(run.sim->state());
  if (run.object_points.empty()) return to_world(*run.spec, moved);
  Points x = run.cloud.points();
  for (size_t k = 0; k < run.object_points.size(); ++k) x.row(run.object_points[k]) = moved.row(long(k));
  return to_world(*run.spec, x);
}

/// The splat file of the object's current state (a splat input), in its own layout: the
/// object's Gaussians rewritten in the kept copy, the others too only when the rest frame or
/// the units differ from the file's (then they turn and scale rigidly).
const formats::PlyFile& deformed_splat_file(ObjectRun& run) {
  const sim::HandleMatrix& Z = run.sim->state();
  const Eigen::Matrix3d& R = run.spec->rest_rotation;
  if (run.splat_frame.elements.empty()) run.splat_frame = run.cloud.splats.layout;
  Eigen::MatrixX3d F = run.cloud_points.deformation_gradients(Z);
  for (long k = 0; k < run.cloud_points.size(); ++k) F.middleRows<3>(3 * k) = R * F.middleRows<3>(3 * k);
  if (run.object_points.empty() || rest_is_the_file(run)) {
    geometry::deform_splats_into(run.splat_frame, run.cloud.splats, run.object_points,
                                 to_world(*run.spec, run.cloud_points.positions(Z)), F);
    return run.splat_frame;
  }
  const long N = run.cloud.splats.size();
  Eigen::MatrixX3d all(3 * N, 3);
  for (long i = 0; i < N; ++i) all.middleRows<3>(3 * i) = R;
  for (long k = 0; k < run.cloud_points.size(); ++k) all.middleRows<3>(3 * input_point(run, k)) = F.middleRows<3>(3 * k);
  geometry::deform_splats_into(run.splat_frame, run.cloud.splats, {}, cloud_positions(run), all);
  return run.splat_frame;
}

/// The deformed point cloud or splat file of one frame, in the input's own layout.
void write_cloud_frame(ObjectRun& run, const std::string& out_dir, const std::string& stem) {
  const sim::HandleMatrix& Z = run.sim->state();
  const sim::WeightedPoints& p = run.cloud_points;
  const Eigen::Matrix3d& R = run.spec->rest_rotation;
  if (run.cloud.kind == geometry::InputKind::Splats) {
    fs::create_directories(fs::path(out_dir) / "splats");
    formats::write_ply_file((fs::path(out_dir) / "splats" / (stem + ".ply")).string(), deformed_splat_file(run));
    return;
  }
  const geometry::PointCloud& c = run.cloud.cloud;
  const Points x = cloud_positions(run);
  Points n(0, 3);
  if (c.normals.rows() > 0) {
    n = c.normals * R.transpose();  // the points left out turn with the rest frame only
    const Eigen::MatrixX3d F = p.deformation_gradients(Z);
    for (long k = 0; k < p.size(); ++k) {
      const long i = input_point(run, k);
      const Eigen::Vector3d n0 = c.normals.row(i).transpose();
      Eigen::Vector3d m = R * (Eigen::Matrix3d(F.middleRows<3>(3 * k)).inverse().transpose() * n0);  // cofactor map
      if (m.allFinite() && m.norm() > 0) m *= n0.norm() / m.norm();
      else m = R * n0;
      n.row(i) = m.transpose();
    }
  }
  fs::create_directories(fs::path(out_dir) / "points");
  geometry::write_point_cloud((fs::path(out_dir) / "points" / (stem + (c.text_format ? ".xyz" : ".ply"))).string(), c, x, n);
}
/// One picture per previewed frame of every object (deformed, a colour each) and the colliders,
/// seen from above the scene's horizon (against gravity) so that the inside of a box shows.
template <class FrameTime>
void write_scene_previews(const Scene& scene, const std::vector<ObjectRun>& runs, const std::vector<ColliderRun>& collider_runs,
                          const std::string& out_dir, const FrameTime& frame_time) {
  static const std::array<std::array<unsigned char, 3>, 6> palette = {
      {{70, 130, 220}, {220, 110, 70}, {90, 180, 110}, {200, 170, 60}, {150, 100, 200}, {80, 190, 200}}};
  const Eigen::Vector3d up = scene.gravity.norm() > 0 ? Eigen::Vector3d(-scene.gravity.normalized()) : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d view = Eigen::Vector3d(0.35, 0.3, 1.0).normalized() + 1.2 * up;
  for (size_t p = 0; p < runs[0].previews.size(); ++p) {
    const long frame = runs[0].previews[p].first;
    std::vector<geometry::TriangleMesh> shown;
    std::vector<std::array<unsigned char, 3>> colours;
    for (size_t i = 0; i < runs.size(); ++i) {
      shown.push_back(runs[i].previews[p].second);
      colours.push_back(palette[i % palette.size()]);
    }
    for (size_t k = 0; k < collider_runs.size(); ++k) {
      shown.push_back(posed(collider_runs[k].mesh, collider_pose_at(scene.colliders[k], frame_time(frame))));
      colours.push_back({190, 140, 90});
    }
    const std::string file = (fs::path(out_dir) / ("scene_preview_" + std::to_string(frame) + ".png")).string();
    io::write_png_preview(file, shown, colours, view);
    logger()->info("preview {}", file);
  }
}

}  // namespace

void apply_boundary(sim::Simulator& sim, const SceneObject& o, const modes::ModeSet& ms, size_t i, bool say) {
  auto log = logger();
  for (size_t b = 0; b < o.boundary.size(); ++b) {
    const BoundaryCondition& bc = o.boundary[b];
    const std::string where = "objects[" + std::to_string(i) + "].boundary[" + std::to_string(b) + "]";
    if (bc.kind == BoundaryCondition::Kind::Held) {
      const bool exact = sim.add_held(*bc.region);
      if (say) log->info("{}: held {} ({})", where, bc.region->describe(), exact ? "exact, built into the modes" : "penalty");
    } else if (bc.kind == BoundaryCondition::Kind::Driven) {
      const auto [id, exact] = sim.add_driven(*bc.region, bc.motion);
      if (say) log->info("{}: driven {} ({})", where, bc.region->describe(), exact ? "exact, its own handle" : "penalty");
    } else if (bc.region) {
      sim.add_pull(*bc.region, bc.force);
    } else if (bc.points.rows() > 0) {
      sim.add_pull(bc.points, bc.force);
    } else {
      const Points p = farthest_point(ms, *bc.farthest_from);
      sim.add_pull(p, bc.force);
      if (say)
        log->info("{}: pull at ({:.4g}, {:.4g}, {:.4g}), the point farthest from {}", where, p(0, 0), p(0, 1), p(0, 2),
                  bc.farthest_from->describe());
    }
  }
}

RunSummary run_scene(const Scene& scene, const std::string& out_dir) {
  auto log = logger();
  check_estimate(scene);  // again: --use-modes and --estimate-error change a parsed scene
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  require(fs::is_directory(out_dir), "cannot create output directory '" + out_dir + "'; check -o");
  std::vector<ObjectRun> runs(scene.objects.size());
  std::vector<ColliderRun> collider_runs(scene.colliders.size());
  for (size_t k = 0; k < scene.colliders.size(); ++k) {
    ColliderRun& c = collider_runs[k];
    c.name = "colliders[" + std::to_string(k) + "] (" + fs::path(scene.colliders[k].mesh).filename().string() + ")";
    try {
      c.mesh = geometry::read_triangle_mesh(scene.colliders[k].mesh);
    } catch (const Error& e) {
      throw Error(c.name + ": " + e.what());
    }
    c.mesh.V *= scene.colliders[k].scale;
  }
  const long geometry_frames = scene.is_static ? scene.load_steps + 1 : scene.frames + 1;
  // objects in contact with each other: every dynamic object whose contact is on, when two are
  long touching = 0;
  for (const SceneObject& o : scene.objects) touching += o.contact;
  const bool object_contact = !scene.is_static && touching >= 2;
  if (!object_contact && !scene.contact.pairs.empty())
    log->warn("contact.pairs is not used: objects touch each other only in dynamic scenes (static ones solve each alone)");
  if (scene.is_static && touching >= 2)
    log->info("a static scene solves each object alone: its objects do not touch each other");
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    ObjectRun& run = runs[i];
    run.spec = &o;
    run.name = scene.objects.size() == 1 ? "object" : "object_" + std::to_string(i);
    const modes::ModeSet ms = io::read_mode_file(o.modes);
    sim::SimulatorOptions opt;
    opt.use_modes = o.use_modes;
    opt.cubature_points = o.cubature_points;
    opt.cubature = o.cubature;
    opt.time_step = scene.time_step;
    opt.is_static = scene.is_static;
    opt.gravity = o.rest_rotation.transpose() * scene.gravity;
    opt.initial_velocity = o.rest_rotation.transpose() * o.initial_velocity;
    opt.solver = scene.solver;
    Points probe_rest(0, 3);
    if (!o.probes.empty()) probe_rest = read_probe_file(o.probes);
    std::string modes_choice;
    if (scene.estimate.enabled || scene.estimate.chooses_modes()) {
      run.estimates = std::make_unique<ObjectEstimates>(ms, o, i, opt, scene.estimate, scene.load_steps);
      if (scene.estimate.chooses_modes()) {
        ObjectEstimates::Choice choice = run.estimates->choose_modes(probe_rest);
        opt.use_modes = choice.modes;
        run.estimate = std::move(choice.estimate);
        modes_choice = choice.account;
        log->info("objects[{}]: {}", i, modes_choice);
      }
    }
    run.sim = std::make_unique<sim::Simulator>(ms, opt);
    run.frame.linear() = o.rest_rotation;
    run.frame.translation() = o.rest_translation;
    apply_boundary(*run.sim, o, ms, i, true);
    // geometry to deform, only what the outputs need
    const bool wants_surface = scene.output.mesh_format != MeshFormat::None || scene.output.vtu || !scene.output.png_frames.empty() ||
                               scene.ground.has_value() || !scene.colliders.empty() || object_contact;
    const bool is_cloud = ms.input_kind == geometry::InputKind::PointCloud || ms.input_kind == geometry::InputKind::Splats;
    if (wants_surface) {
      if (!o.surface.empty()) {
        run.rest_surface = geometry::read_triangle_mesh(o.surface);
        run.has_surface = true;
      } else if (modes::is_primitive(ms.settings.input)) {
        const auto box = modes::make_solid(ms.settings.input)->bounds();
        run.rest_surface = io::box_surface(box.lo, box.hi, 40);
        run.contact_surface = io::box_surface(box.lo, box.hi, 8);  // flat faces: a coarse grid touches as the fine one
        run.has_surface = true;
      } else if (!is_cloud && fs::exists(ms.settings.input)) {
        run.rest_surface = geometry::read_triangle_mesh(ms.settings.input);
        run.rest_surface.V *= ms.settings.input_scale;
        run.has_surface = true;
      } else if (ms.volume_boundary.F.rows() > 0) {
        // a point cloud or splats (or a mesh that moved): the closed surface of the volume found
        run.rest_surface = ms.volume_boundary;
        run.has_surface = true;
      } else {
        log->warn("objects[{}]: the mode file's input '{}' is not found and no surface is given: no mesh output", i,
                  ms.settings.input);
      }
      if (run.has_surface) run.surface = run.sim->skin(run.rest_surface.V);
      if (run.contact_surface.F.rows() == 0) run.contact_surface = run.rest_surface;
    }
    if (is_cloud && (scene.output.points || scene.output.skinning)) {
      if (fs::exists(ms.settings.input)) {
        run.cloud = geometry::read_input_geometry(ms.settings.input, ms.settings.input_scale);
        const bool gradients = run.cloud.kind == geometry::InputKind::Splats || run.cloud.cloud.normals.rows() > 0;
        // only the object's points move (the crop without its floaters, ffbuild's log)
        run.object_points = ms.object_points;
        const Points& all = run.cloud.points();
        require(run.object_points.empty() || run.object_points.back() < all.rows(),
                "objects[" + std::to_string(i) + "]: the mode file's object points reach index " +
                    std::to_string(run.object_points.empty() ? 0 : run.object_points.back()) + " but '" + ms.settings.input +
                    "' has " + std::to_string(all.rows()) + " points: the input changed since ffbuild; rebuild the modes");
        Points object(long(run.object_points.size()), 3);
        for (size_t k = 0; k < run.object_points.size(); ++k) object.row(long(k)) = all.row(run.object_points[k]);
        run.cloud_points.rest = run.object_points.empty() ? all : object;
        run.cloud_points.weights = run.sim->handle_weights(run.cloud_points.rest, gradients || scene.output.skinning);
        if (scene.output.skinning) {
          // the compact output: what a renderer needs to deform every point from /frames/z
          io::SkinningFile f;
          f.input = ms.settings.input;
          f.input_hash = ms.input_hash;
          f.input_scale = ms.settings.input_scale;
          f.rest = run.cloud_points.rest;
          f.weights = run.cloud_points.weights;
          f.input_index = run.object_points;
          if (f.input_index.empty())
            for (long k = 0; k < f.rest.rows(); ++k) f.input_index.push_back(int(k));
          f.object_to_world.topLeftCorner<3, 3>() = o.rest_rotation;
          f.object_to_world.topRightCorner<3, 1>() = o.rest_translation;
          const std::string file = (fs::path(out_dir) / (run.name + "_skinning.h5")).string();
          io::write_skinning_file(file, f);
          log->info("objects[{}]: skinning of {} points written to {}", i, f.rest.rows(), file);
        }
        run.has_cloud = true;
      } else {
        log->warn("objects[{}]: the mode file's input '{}' is not found: no point output", i, ms.settings.input);
      }
    }
    // contact samples: the surface vertices (at most ~4000 of them)
    Points picked(0, 3);
    if (scene.ground || !scene.colliders.empty()) {
      const Points samples = run.has_surface ? Points(run.rest_surface.V) : ms.quadrature.points;
      const long stride = std::max<long>(1, samples.rows() / 4000);
      picked.resize(samples.rows() / stride, 3);
      for (long k = 0; k < picked.rows(); ++k) picked.row(k) = samples.row(k * stride);
    }
    for (size_t k = 0; k < scene.colliders.size(); ++k) {
      sim::ColliderContact contact;
      contact.distance = scene.contact.distance;
      contact.stiffness = scene.contact.stiffness;
      contact.friction = scene.colliders[k].friction >= 0 ? scene.colliders[k].friction : scene.contact.friction;
      contact.slip_velocity = scene.contact.slip_velocity;
      const double start = 0;
      try {
        run.colliders.push_back(run.sim->add_collider(collider_runs[k].mesh, contact, picked,
                                                      run.frame.inverse() * collider_pose_at(scene.colliders[k], start),
                                                      collider_runs[k].name));
      } catch (const Error& e) {
        throw Error("objects[" + std::to_string(i) + "] (" + o.modes + "): " + e.what() + " (in the object's rest frame)");
      }
    }
    if (scene.ground) {
      const Eigen::Vector3d n = o.rest_rotation.transpose() * scene.ground->normal.normalized();
      const double d = scene.ground->offset / scene.ground->normal.norm() - scene.ground->normal.normalized().dot(o.rest_translation);
      sim::GroundContact contact;
      contact.normal = n;
      contact.offset = d;
      contact.stiffness = scene.ground->stiffness;
      contact.distance = scene.ground->distance;
      contact.friction = scene.ground->friction;
      contact.slip_velocity = scene.ground->slip_velocity;
      try {
        run.sim->set_ground(contact, picked);
      } catch (const Error& e) {
        throw Error("objects[" + std::to_string(i) + "] (" + o.modes + "): " + e.what() + " (in the object's rest frame)");
      }
    }
    run.probes = run.sim->skin(probe_rest);
    const std::string traj = (fs::path(out_dir) / object_file_name(scene.output.trajectory, i, scene.objects.size())).string();
    std::vector<std::string> contact_bodies;
    if (scene.ground) contact_bodies.push_back("ground");
    for (const ColliderRun& c : collider_runs) contact_bodies.push_back(c.name);
    if (object_contact && o.contact) contact_bodies.push_back("objects");
    io::TrajectoryExtras extras;
    extras.error_estimates = run.estimates != nullptr;
    extras.modes_choice = modes_choice;
    run.writer = std::make_unique<io::TrajectoryWriter>(traj, 12 * run.sim->handles(), to_world(o, probe_rest), scene.source,
                                                        "reduced", contact_bodies, extras);
    log->info("objects[{}]: {} ({} modes used + {} driven handles, {} cubature points), trajectory {}", i, o.modes,
              run.sim->modes_used(), run.sim->handles() - run.sim->modes_used(), run.sim->cubature().size(), traj);
  }

  // the objects in contact, stepped together
  std::unique_ptr<sim::World> world;
  if (object_contact) {
    sim::WorldContact contact;
    contact.distance = scene.contact.distance;
    contact.stiffness = scene.contact.stiffness;
    contact.friction = scene.contact.friction;
    contact.slip_velocity = scene.contact.slip_velocity;
    world = std::make_unique<sim::World>(contact);
    for (size_t i = 0; i < runs.size(); ++i) {
      ObjectRun& run = runs[i];
      if (!run.spec->contact) continue;
      require(run.contact_surface.F.rows() > 0, "objects[" + std::to_string(i) + "] (" + run.spec->modes +
                                                   "): contact with the other objects needs a surface; give objects[" +
                                                   std::to_string(i) + "].surface or set objects[" + std::to_string(i) + "].contact false");
      run.world_index = world->add_object(*run.sim, run.frame, run.contact_surface,
                                          "objects[" + std::to_string(i) + "] (" + fs::path(run.spec->modes).filename().string() + ")");
    }
    for (const Scene::Contact::Pair& p : scene.contact.pairs)
      world->set_friction(runs[size_t(p.a)].world_index, runs[size_t(p.b)].world_index, p.friction);
    log->info("{} objects in contact with each other, solved together", world->objects());
  }

  auto emit = [&](ObjectRun& run, long frame, double time, const sim::StepReport* report) {
    io::FrameRecord fr;
    fr.time = time;
    fr.z = sim::flatten_handles(run.sim->state());
    fr.elastic_energy = report ? report->elastic_energy : run.sim->elastic_energy();
    fr.kinetic_energy = run.sim->kinetic_energy();
    fr.total_energy = report ? report->energy : 0.0;
    fr.newton_iterations = report ? report->iterations : 0;
    fr.gradient_norm = report ? report->gradient_norm : 0.0;
    fr.converged = report ? report->converged : true;
    fr.probes = to_world(*run.spec, run.probes.positions(run.sim->state()));
    fr.contact_forces.resize(long(scene.ground.has_value()) + long(run.colliders.size()) + long(run.world_index >= 0), 3);
    long row = 0;
    if (scene.ground) fr.contact_forces.row(row++) = (run.frame.linear() * run.sim->ground_force()).transpose();
    for (int id : run.colliders) fr.contact_forces.row(row++) = (run.frame.linear() * run.sim->collider_force(id)).transpose();
    if (run.world_index >= 0) fr.contact_forces.row(row++) = world->contact_force(run.world_index).transpose();
    const bool last = frame == geometry_frames - 1;
    if (last && run.estimate) {
      const sim::ErrorEstimate& e = *run.estimate;
      io::EstimateRecord rec;
      rec.modes = e.modes;
      rec.enlarged_modes = e.enlarged_modes;
      rec.probe_mse = e.probes.points > 0 ? e.probes.normalized_mse : std::nan("");
      rec.probe_max = e.probes.points > 0 ? e.probes.normalized_max : std::nan("");
      rec.body_mse = e.body.normalized_mse;
      rec.body_max = e.body.normalized_max;
      rec.seconds = e.seconds;
      rec.probe_error = e.probe_error * run.spec->rest_rotation.transpose();  // world frame
      fr.estimate = rec;
    }
    run.writer->append(fr);
    char stem[64];
    std::snprintf(stem, sizeof stem, "%s_%05ld", run.name.c_str(), frame);
    if (run.has_cloud && scene.output.points && (frame % scene.output.every == 0 || last)) write_cloud_frame(run, out_dir, stem);
    if (!run.has_surface) return;
    geometry::TriangleMesh m;
    auto deformed = [&]() -> const geometry::TriangleMesh& {
      if (m.V.rows() == 0) {
        m.F = run.rest_surface.F;
        m.V = to_world(*run.spec, run.surface.positions(run.sim->state()));
      }
      return m;
    };
    if (frame % scene.output.every == 0 || last) {
      if (scene.output.mesh_format != MeshFormat::None) {
        fs::create_directories(fs::path(out_dir) / "meshes");
        const std::string file = (fs::path(out_dir) / "meshes" / (std::string(stem) + "." + option_name(scene.output.mesh_format))).string();
        if (scene.output.mesh_format == MeshFormat::Obj) io::write_obj(file, deformed());
        else io::write_ply(file, deformed());
      }
      if (scene.output.vtu) {
        fs::create_directories(fs::path(out_dir) / "vtu");
        geometry::TriangleMesh rest_world = run.rest_surface;
        rest_world.V = to_world(*run.spec, run.rest_surface.V);
        io::write_vtu((fs::path(out_dir) / "vtu" / (std::string(stem) + ".vtu")).string(), deformed(), rest_world);
        run.pvd.emplace_back(time, "vtu/" + std::string(stem) + ".vtu");
        io::write_pvd((fs::path(out_dir) / (run.name + ".pvd")).string(), run.pvd);
      }
    }
    for (long want : scene.output.png_frames)
      if (want == frame || (want < 0 && want + geometry_frames == frame)) {
        run.previews.emplace_back(frame, deformed());
        if (run.has_cloud && run.cloud.kind == geometry::InputKind::Splats)
          run.splat_previews.emplace_back(frame, geometry::splats_from_ply(deformed_splat_file(run), run.name));
      }
  };

  // the colliders where the scene puts them, every frame the objects are written
  const auto frame_time = [&](long frame) { return scene.is_static ? double(frame) / double(geometry_frames - 1) : frame * scene.time_step; };
  auto emit_colliders = [&](long frame) {
    const bool last = frame == geometry_frames - 1;
    if (!(frame % scene.output.every == 0 || last)) return;
    for (size_t k = 0; k < collider_runs.size(); ++k) {
      ColliderRun& c = collider_runs[k];
      const geometry::TriangleMesh now = posed(c.mesh, collider_pose_at(scene.colliders[k], frame_time(frame)));
      char stem[64];
      std::snprintf(stem, sizeof stem, "collider_%zu_%05ld", k, frame);
      if (scene.output.mesh_format != MeshFormat::None) {
        fs::create_directories(fs::path(out_dir) / "meshes");
        const std::string file = (fs::path(out_dir) / "meshes" / (std::string(stem) + "." + option_name(scene.output.mesh_format))).string();
        if (scene.output.mesh_format == MeshFormat::Obj) io::write_obj(file, now);
        else io::write_ply(file, now);
      }
      if (scene.output.vtu) {
        fs::create_directories(fs::path(out_dir) / "vtu");
        io::write_vtu((fs::path(out_dir) / "vtu" / (std::string(stem) + ".vtu")).string(), now,
                      posed(c.mesh, collider_pose_at(scene.colliders[k], 0)));
        c.pvd.emplace_back(frame_time(frame), "vtu/" + std::string(stem) + ".vtu");
        io::write_pvd((fs::path(out_dir) / ("collider_" + std::to_string(k) + ".pvd")).string(), c.pvd);
      }
    }
  };

  RunSummary summary;
  for (auto& run : runs) emit(run, 0, 0.0, nullptr);
  emit_colliders(0);
  long iterations = 0;
  double solve_seconds = 0;
  const long steps = geometry_frames - 1;
  for (long f = 1; f <= steps; ++f) {
    // where each collider is at the end of this step, in each object's frame
    for (ObjectRun& run : runs) {
      const double next = scene.is_static ? double(f) / double(steps) : run.sim->time() + scene.time_step;
      for (size_t k = 0; k < run.colliders.size(); ++k)
        run.sim->set_collider_pose(run.colliders[k], run.frame.inverse() * collider_pose_at(scene.colliders[k], next));
    }
    sim::StepReport world_report;
    if (world) {
      Stopwatch step_clock;
      world_report = world->step();
      solve_seconds += step_clock.seconds();
      iterations += world_report.iterations;
      if (!world_report.converged) {  // one solve for all of them: said once
        const std::string msg = "the objects in contact, step " + std::to_string(f) + ": " + world_report.message;
        summary.failures.push_back(msg);
        log->error("{}", msg);
      }
    }
    for (size_t i = 0; i < runs.size(); ++i) {
      sim::StepReport r;
      if (runs[i].world_index >= 0) {
        r = world_report;  // the joint solve's, with this object's own energies
        r.elastic_energy = runs[i].sim->elastic_energy();
        r.kinetic_energy = runs[i].sim->kinetic_energy();
      } else {
        Stopwatch step_clock;
        r = scene.is_static ? runs[i].sim->solve_static(double(f) / double(steps)) : runs[i].sim->step();
        solve_seconds += step_clock.seconds();
        iterations += r.iterations;
      }
      ++summary.steps;
      if (!r.converged) {
        ++summary.not_converged;
        if (runs[i].world_index < 0) {
          const std::string msg = "objects[" + std::to_string(i) + "] " + (scene.is_static ? "load step " : "step ") +
                                  std::to_string(f) + ": " + r.message;
          summary.failures.push_back(msg);
          log->error("{}", msg);
        }
      }
      if (f == steps && runs[i].estimates && !runs[i].estimate) {
        runs[i].estimate = runs[i].estimates->estimate(*runs[i].sim, runs[i].probes.rest);
        const sim::ErrorEstimate& e = *runs[i].estimate;
        log->info("objects[{}]: estimated error of the answer with m = {} (against {} modes, {} Newton iterations, {:.2f} s): {}", i,
                  e.modes, e.enlarged_modes, e.iterations, e.seconds, describe(e));
      }
      emit(runs[i], f, scene.is_static ? double(f) / double(steps) : runs[i].sim->time(), &r);
      if (f == steps || f % std::max<long>(1, steps / 10) == 0)
        log->info("{}frame {}/{}: {} Newton iterations, {} factorisations, |g| {:.3e}, elastic energy {:.6g} J{}",
                  runs.size() > 1 ? "objects[" + std::to_string(i) + "] " : std::string(), f, steps, r.iterations, r.factorizations,
                  r.gradient_norm, r.elastic_energy, r.converged ? "" : " NOT CONVERGED");
    }
    emit_colliders(f);
  }
  summary.frames = geometry_frames;
  summary.seconds = solve_seconds;
  summary.newton_per_step = summary.steps ? double(iterations) / double(summary.steps) : 0.0;
  for (auto& run : runs)
    for (const auto& [frame, mesh] : run.previews) {
      geometry::TriangleMesh rest_world = run.rest_surface;
      rest_world.V = to_world(*run.spec, run.rest_surface.V);
      const std::string file = (fs::path(out_dir) / (run.name + "_preview_" + std::to_string(frame) + ".png")).string();
      std::vector<geometry::TriangleMesh> shown = {rest_world, mesh};
      std::vector<std::array<unsigned char, 3>> colours = {{200, 200, 200}, {70, 130, 220}};
      for (size_t k = 0; k < collider_runs.size(); ++k) {
        shown.push_back(posed(collider_runs[k].mesh, collider_pose_at(scene.colliders[k], frame_time(frame))));
        colours.push_back({190, 140, 90});
      }
      io::write_png_preview(file, shown, colours, Eigen::Vector3d(0.35, 0.3, 1.0));
      log->info("preview {}", file);
    }
  // splat objects drawn as splats too, by a camera that frames the object at rest from the
  // surface preview's side (the same camera for every frame, so the frames compare)
  for (auto& run : runs) {
    if (run.splat_previews.empty()) continue;
    const io::SplatCamera camera = scene.output.splat_camera
                                       ? *scene.output.splat_camera
                                       : io::framing_camera(to_world(*run.spec, run.cloud_points.rest), Eigen::Vector3d(0.35, 0.3, 1.0));
    for (const auto& [frame, splats] : run.splat_previews) {
      const std::string file = (fs::path(out_dir) / (run.name + "_splats_" + std::to_string(frame) + ".png")).string();
      io::write_splat_preview(file, splats, camera);
      log->info("splat preview {}", file);
    }
  }
  if (runs.size() > 1) write_scene_previews(scene, runs, collider_runs, out_dir, frame_time);
  return summary;
}

}  // namespace freeform::scene
