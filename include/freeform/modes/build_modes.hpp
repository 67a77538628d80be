#pragma once
// The whole "training" stage as one library call (ffbuild is a thin CLI around it):
// geometry -> grid quadrature -> materials -> RKPM kernels and basis -> Hw, M ->
// generalized eigenproblem -> skinning weights (+ driven handles for boundary-aware modes).
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "freeform/eigen/eigen_result.hpp"
#include "freeform/geometry/solid.hpp"
#include "freeform/geometry/volume_recovery.hpp"
#include "freeform/material/material.hpp"
#include "freeform/modes/pressure_space.hpp"
#include "freeform/modes/skinning_basis.hpp"
#include "freeform/quadrature/grid_quadrature.hpp"

namespace freeform::modes {

/// Every setting of a build. Lengths left at 0 are chosen from the object's size (resolve()).
struct BuildSettings {
  std::string input;                  ///< mesh, point cloud or splat file, or "box:LXxLYxLZ" ([0,LX]x[0,LY]x[0,LZ])
  double input_scale = 1;             ///< every length of the input file is multiplied by this (e.g. 0.001 for mm)
  geometry::VolumeSettings volume;    ///< how a closed volume is found for inputs that are not closed meshes
  int modes = 16;                     ///< m, including the constant mode of a free-boundary basis
  material::Material material;
  std::vector<material::MaterialOverride> material_overrides;
  double kernel_spacing = 0;          ///< h_k (m); 0: (enclosed volume / 320)^(1/3)
  double kernel_radius = 2.5;         ///< support radius as a multiple of h_k
  int kernel_outer_layers = 1;        ///< node layers outside the bounding box
  bool drop_underresolved_kernels = true;  ///< drop nodes whose support the quadrature cannot resolve (build_modes.cpp)
  double kernel_jitter = 0;           ///< each node moved by a uniform random offset of up to this x h_k per axis (0..0.5)
  int kernel_seed = 1;                ///< seed of the jitter (the build stays deterministic)
  double quad_spacing = 0;            ///< h_q (m); 0: h_k / 4
  int quad_cross_samples = 4;         ///< sub-lines per cell side for partial cells
  double window_sigma = 0.5;          ///< Gaussian width of the window, relative to the radius
  double max_moment_condition = 1e8;  ///< refuse moment matrices worse than this
  std::vector<geometry::Region> held_regions, driven_regions;
  double blend_width = 0;             ///< delta (m); 0: h_k
  std::string eigensolver = "auto";   ///< auto (dense below 400 kernels), arpack, dense
  double eigen_tolerance = 1e-12;
  bool complete_clusters = false;     ///< extend m to the end of a degenerate eigenvalue cluster
  bool fit_cubature = true;           ///< ffbuild: fit the dynamics cubature for m and store it (sim/fitted_cubature.hpp)
};

/// Everything a build produces (what the mode file stores).
/// A fitted elastic-energy cubature stored with the modes (sim/fitted_cubature.hpp), for the
/// file's m modes and driven handles: quadrature point indices and weights (m^3).
struct StoredCubature {
  std::vector<long> source;
  VectorX weights;
  long modes = 0;
  double tolerance = 0;  ///< the fit tolerance it was made with
  double training_residual = 0, validation_residual = 0;
  bool empty() const { return source.empty(); }
};

struct ModeSet {
  BuildSettings settings;             ///< with every automatic value resolved
  quadrature::Quadrature quadrature;
  material::PointMaterials materials;
  SkinningBasis basis;
  eigen::EigenResult eigen;
  RowMatrixX weights;                 ///< Q x m, eigenmode weights at the quadrature points
  RowMatrixX driven_weights;          ///< Q x n_driven
  long active_kernels = 0;            ///< kernels in the eigenproblem (K of Hw)
  long spurious_modes = 0;            ///< zero-energy modes beyond the expected (0 when healthy)
  long underresolved_kernels = 0;     ///< nodes dropped because the quadrature cannot resolve their support (build_modes.cpp)
  rkpm::MomentStats moment;
  double enclosed_volume = 0;         ///< the solid's own volume (before held/driven regions are removed)
  std::string input_kind = "box";     ///< box, mesh, point cloud, Gaussian splats
  std::string volume_method = "box";  ///< box, mesh (a closed mesh as given) or alpha_wrap
  double input_volume = 0;            ///< a closed input mesh's own enclosed volume (NaN when open, box: exact)
  geometry::TriangleMesh volume_boundary;  ///< the closed surface integrated over (empty for the box)
  double bounding_length = 0;         ///< longest side of the bounding box
  std::string input_hash;             ///< xxh64 of the input file ("" for primitives)
  StoredCubature cubature;            ///< empty unless fitted (ffbuild does by default)
  /// The locking-free energy's pressure space (pressure_space.hpp) at the default degree for m:
  /// its frame serves every m' <= m a simulation uses. Empty in files written before ffbuild stored it.
  PressureSpace pressure;
  std::vector<std::pair<std::string, double>> timings;  ///< stage name -> seconds
  std::vector<std::string> warnings;
};

/// Turns settings.input into a solid: "box:5x1x1" or a closed mesh file.
std::unique_ptr<geometry::Solid> make_solid(const std::string& input);
/// True for "box:..." inputs (primitives, no file).
bool is_primitive(const std::string& input);

/// Checks the settings that do not depend on the geometry (counts, materials, factors).
/// Throws freeform::Error naming the option to change.
void validate(const BuildSettings& settings);

/// Checks settings and fills the automatic values for `solid`. Throws freeform::Error naming the
/// option to change.
BuildSettings resolve(const BuildSettings& settings, const geometry::Solid& solid);

/// Runs the pipeline. Logs each stage with its time through freeform::logger().
ModeSet build_modes(const BuildSettings& settings);
ModeSet build_modes(const BuildSettings& settings, const geometry::Solid& solid);

}  // namespace freeform::modes
