#pragma once
// How a closed volume is found for an input that is not a closed mesh (geometry/volume_recovery.hpp):
// the settings alone, so that a build's record carries them without the readers.
#include <string>

namespace freeform::geometry {

struct VolumeSettings {
  std::string method = "auto";        ///< auto (mesh if closed, else alpha_wrap), mesh, alpha_wrap
  double alpha = 0;                   ///< wrap alpha (m); 0: bounding-box diagonal / 50, raised until the wrap is solid
  double offset = 0;                  ///< wrap offset (m); 0: alpha / 30
  double min_component_fraction = 0.01;  ///< drop wrapped parts smaller than this fraction of the largest
  double splat_min_opacity = 0.1;     ///< Gaussians fainter than this (after the sigmoid) are ignored
  double splat_extent = 2.0;          ///< ellipsoid half-axes in standard deviations
};

/// Checks the settings (names the option on error).
void validate(const VolumeSettings& settings);

}  // namespace freeform::geometry
