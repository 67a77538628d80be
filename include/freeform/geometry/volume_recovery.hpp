#pragma once
// From any input to the closed surface of a solid (docs/geometry.md): a closed mesh is its own
// boundary; anything else (open or non-manifold meshes, overlapping parts, point clouds,
// splats) is alpha-wrapped. Splats are first turned into points on their ellipsoids, so the
// wrap follows the body the Gaussians describe rather than the cloud of their centres.
#include <limits>
#include <string>
#include <vector>

#include "freeform/geometry/input_geometry.hpp"
#include "freeform/geometry/volume_settings.hpp"

namespace freeform::geometry {

struct RecoveredVolume {
  TriangleMesh boundary;              ///< closed, outward oriented
  VolumeMethod method = VolumeMethod::Mesh;  ///< Mesh or AlphaWrap: what was done
  double volume = 0;                  ///< enclosed by `boundary`
  double input_volume = std::numeric_limits<double>::quiet_NaN();  ///< the input mesh's own, when closed
  double alpha = 0, offset = 0;       ///< the wrap's (0 for "mesh")
  long wrapped_points = 0;            ///< points given to the wrap (splat ellipsoid samples, cloud points)
  long dropped_components = 0;
  /// Point clouds and splats: the indices of the input points that are the object (in the crop
  /// and near the solid, geometry/object_selection.hpp); empty when every point is.
  std::vector<int> object_points;
  long cropped_out = 0;               ///< points outside the crop
  long floaters = 0;                  ///< points in the crop farther than floater_distance from the solid
  double floater_distance = 0;        ///< as used (the wrap's alpha when the setting is 0)
  double seconds = 0;
};

/// Throws freeform::Error when no solid can be found (a point cloud too sparse even at the
/// largest alpha tried, every splat below the opacity threshold, method "mesh" on an open mesh),
/// saying which option to change.
RecoveredVolume recover_volume(const InputGeometry& input, const VolumeSettings& settings);

/// The points a splat file's volume is wrapped from: per Gaussian at least `min_opacity` (and
/// in `keep`, when given), its centre and the six ends of its ellipsoid's axes at `extent`
/// standard deviations.
Points splat_volume_samples(const GaussianSplats& splats, double min_opacity, double extent,
                            const std::vector<char>* keep = nullptr);

}  // namespace freeform::geometry
