#pragma once
// Every setting of a mode build (modes/build_modes.hpp) and its table (core/settings_table.hpp):
// the build config, ffbuild's flags, the mode file's record and docs/config.md all follow it.
#include <string>
#include <vector>

#include "freeform/core/settings_table.hpp"
#include "freeform/geometry/region.hpp"
#include "freeform/geometry/volume_settings.hpp"
#include "freeform/material/material.hpp"

namespace freeform::modes {

/// Which solver finds the eigenmodes: auto (dense below 400 kernels, ARPACK's shift-invert
/// above), arpack, dense (eigen/).
enum class Eigensolver { Auto, Arpack, Dense };

/// Every setting of a build. Lengths left at 0 are chosen from the object's size (resolve()).
struct BuildSettings {
  std::string input;                  ///< mesh, point cloud or splat file, or "box:LXxLYxLZ" ([0,LX]x[0,LY]x[0,LZ])
  double input_scale = 1;             ///< every length of the input file is multiplied by this (e.g. 0.001 for mm)
  geometry::VolumeSettings volume;    ///< how a closed volume is found for inputs that are not closed meshes
  int modes = 16;                     ///< m, including the constant mode of a free-boundary basis
  material::Material material;
  std::vector<material::MaterialOverride> material_overrides;
  /// Per-point materials from the input PLY's vertex properties of these names ("" : none),
  /// each quadrature point taking its nearest point's (material/material_samples.hpp).
  std::string youngs_property, poisson_property, density_property;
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
  Eigensolver eigensolver = Eigensolver::Auto;
  double eigen_tolerance = 1e-12;
  bool complete_clusters = false;     ///< extend m to the end of a degenerate eigenvalue cluster
  bool fit_cubature = true;           ///< ffbuild: fit the dynamics cubature for m and store it (sim/fitted_cubature.hpp)
};

/// Every setting's key, flag, type, default, range and doc, in the order docs/config.md lists them.
const std::vector<SettingField<BuildSettings>>& build_settings_table();

/// The list of regions a custom setting's key names (boundary.held, boundary.driven,
/// crop.regions), or nullptr for any other key.
std::vector<geometry::Region>* region_list(BuildSettings& settings, const std::string& key);

/// Checks every setting against its range in the table, and the materials of the overrides.
/// Throws freeform::Error naming the setting's key (e.g. "kernel.radius must be >= 1 (got 0.5)").
void validate(const BuildSettings& settings);

}  // namespace freeform::modes

template <>
struct freeform::OptionNames<freeform::modes::Eigensolver> {
  using E = modes::Eigensolver;
  static constexpr std::array<std::pair<E, const char*>, 3> names{{{E::Auto, "auto"}, {E::Arpack, "arpack"}, {E::Dense, "dense"}}};
};
