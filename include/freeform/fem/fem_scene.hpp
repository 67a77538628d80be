#pragma once
// Runs a scene file with the full-order FEM reference instead of the reduced model (ffref,
// ffcompare): the same objects (geometry and material from each object's mode file), the same
// regions, loads, load steps or time steps, and the same probe output, so any scene can be run
// both ways and compared point by point.
#include <string>

#include "freeform/fem/tet_mesh.hpp"
#include "freeform/modes/mode_set.hpp"
#include "freeform/scene/scene.hpp"

namespace freeform::fem {

struct FemSceneSettings {
  double element_size = 0;    ///< edge length of the linear tets before elevation (m); 0: shortest side / 6
  double tolerance = 1e-10;   ///< Newton: largest node move < tolerance * L
};

/// The FEM reference's settings: key, flag (ffref, ffcompare), type, default, range, doc.
const std::vector<SettingField<FemSceneSettings>>& fem_settings_table();

/// The tetrahedral mesh of a mode file's object: a structured box mesh with node planes on the
/// axis-aligned faces of the scene's held and driven regions, or CGAL's mesh of a closed input.
/// `element_size` 0 means the shortest side / 6; the size used lands in `used_size`.
TetMesh object_tet_mesh(const modes::ModeSet& modes, const scene::SceneObject& object, double element_size,
                        double* used_size = nullptr);

struct FemRunSummary {
  scene::RunSummary run;
  long nodes = 0, elements = 0, free_dofs = 0;
  double mesh_seconds = 0;
  double element_size = 0;
};

/// Runs `scene` with FEM and writes one trajectory per object into `out_dir` (same names as
/// the reduced run's, /meta/method = "fem", no reduced state).
FemRunSummary run_scene_fem(const scene::Scene& scene, const std::string& out_dir, const FemSceneSettings& settings);

}  // namespace freeform::fem
