#pragma once
// How a closed volume is found for an input that is not a closed mesh (geometry/volume_recovery.hpp):
// the settings alone, so that a build's record carries them without the readers.
#include <string>
#include <vector>

#include "freeform/core/option_names.hpp"
#include "freeform/geometry/region.hpp"

namespace freeform::geometry {

/// auto: a closed mesh as it is, anything else alpha-wrapped; mesh: the mesh itself (closed);
/// alpha_wrap: always the wrap.
enum class VolumeMethod { Auto, Mesh, AlphaWrap };

struct VolumeSettings {
  VolumeMethod method = VolumeMethod::Auto;
  double alpha = 0;                   ///< wrap alpha (m); 0: bounding-box diagonal / 50, raised until the wrap is solid
  double offset = 0;                  ///< wrap offset (m); 0: alpha / 30
  double min_component_fraction = 0.01;  ///< drop wrapped parts smaller than this fraction of the largest
  double splat_min_opacity = 0.1;     ///< Gaussians fainter than this (after the sigmoid) are ignored
  double splat_extent = 2.0;          ///< ellipsoid half-axes in standard deviations
  /// The crop (point clouds and splats): only the points inside one of the regions or listed
  /// by index become the object; none of either: every point. geometry/object_selection.hpp.
  std::vector<Region> crop_regions;
  std::vector<long> crop_indices;
  double floater_distance = 0;        ///< points farther than this from the solid are floaters; 0: the wrap's alpha
};

/// Checks the settings (names the option on error).
void validate(const VolumeSettings& settings);

}  // namespace freeform::geometry

template <>
struct freeform::OptionNames<freeform::geometry::VolumeMethod> {
  using E = geometry::VolumeMethod;
  static constexpr std::array<std::pair<E, const char*>, 3> names{{{E::Auto, "auto"}, {E::Mesh, "mesh"}, {E::AlphaWrap, "alpha_wrap"}}};
};
