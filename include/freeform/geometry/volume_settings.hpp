#pragma once
// How a closed volume is found for an input that is not a closed mesh (geometry/volume_recovery.hpp):
// the settings alone, so that a build's record carries them without the readers.
#include <string>

#include "freeform/core/option_names.hpp"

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
};

/// Checks the settings (names the option on error).
void validate(const VolumeSettings& settings);

}  // namespace freeform::geometry

template <>
struct freeform::OptionNames<freeform::geometry::VolumeMethod> {
  using E = geometry::VolumeMethod;
  static constexpr std::array<std::pair<E, const char*>, 3> names{{{E::Auto, "auto"}, {E::Mesh, "mesh"}, {E::AlphaWrap, "alpha_wrap"}}};
};
