#pragma once
// What a mode build produces and a mode file holds (io/mode_file.hpp): the runtime data a
// simulator needs (quadrature, materials, basis, weights, cubature, pressure space) and the
// build's record (settings, timings, warnings, diagnostics).
#include <string>
#include <utility>
#include <vector>

#include "freeform/eigen/eigen_result.hpp"
#include "freeform/geometry/input_kind.hpp"
#include "freeform/geometry/triangle_mesh.hpp"
#include "freeform/material/material.hpp"
#include "freeform/modes/build_settings.hpp"
#include "freeform/modes/pressure_space.hpp"
#include "freeform/modes/skinning_basis.hpp"
#include "freeform/quadrature/grid_quadrature.hpp"

namespace freeform::modes {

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
  geometry::InputKind input_kind = geometry::InputKind::Box;
  std::string volume_method = "box";  ///< box, mesh (a closed mesh as given) or alpha_wrap
  double input_volume = 0;            ///< a closed input mesh's own enclosed volume (NaN when open, box: exact)
  geometry::TriangleMesh volume_boundary;  ///< the closed surface integrated over (empty for the box)
  /// Point clouds and splats: the input points that are the object (the crop without its
  /// floaters, geometry/object_selection.hpp); empty when every point is.
  std::vector<int> object_points;
  double bounding_length = 0;         ///< longest side of the bounding box
  std::string input_hash;             ///< xxh64 of the input file ("" for primitives)
  StoredCubature cubature;            ///< empty unless fitted (ffbuild does by default)
  /// The locking-free energy's pressure space (pressure_space.hpp) at the default degree for m:
  /// its frame serves every m' <= m a simulation uses. Empty in files written before ffbuild stored it.
  PressureSpace pressure;
  std::vector<std::pair<std::string, double>> timings;  ///< stage name -> seconds
  std::vector<std::string> warnings;
};

}  // namespace freeform::modes
