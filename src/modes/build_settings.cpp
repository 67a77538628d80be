// The build settings' table (include/freeform/modes/build_settings.hpp): the one place that
// says what each setting is called, what it may be and what it means.
#include "freeform/modes/build_settings.hpp"

namespace freeform::modes {

namespace {
using S = BuildSettings;
using F = SettingField<S>;

std::vector<F> make_table() {
  const FieldRange poisson_range{-1, 0.5, true, true};
  const FieldRange fraction{0, 1, false, true};
  return {
      setting<S>("input", "", [](S& s) -> auto& { return s.input; }, "(command line)", any_value(),
                 "mesh, point cloud or splat file, or `box:LXxLYxLZ` (docs/inputs.md); a relative path is relative to the config file"),
      setting<S>("input_scale", "--scale", [](S& s) -> auto& { return s.input_scale; }, "1", positive(),
                 "every length of the input multiplied by this (0.001 for mm)"),
      setting<S>("fit_cubature", "--no-cubature", [](S& s) -> auto& { return s.fit_cubature; }, "true", any_value(),
                 "fit the dynamics cubature for the m modes and store it in `/cubature` (ffsim fits at load without it); its time is the `cubature` stage"),
      setting<S>("volume.method", "--volume-method", [](S& s) -> auto& { return s.volume.method; }, "auto", any_value(),
                 "`auto`: a closed mesh as it is, anything else alpha-wrapped; `mesh`: the closed mesh itself; `alpha_wrap`: always the wrap"),
      setting<S>("volume.alpha", "--alpha", [](S& s) -> auto& { return s.volume.alpha; }, "0 = diagonal / 50, doubled while hollow",
                 positive_or_auto(), "alpha-wrap alpha (m, after scaling)"),
      setting<S>("volume.offset", "", [](S& s) -> auto& { return s.volume.offset; }, "0 = alpha / 30", positive_or_auto(),
                 "alpha-wrap offset (m)"),
      setting<S>("volume.min_component_fraction", "", [](S& s) -> auto& { return s.volume.min_component_fraction; }, "0.01", fraction,
                 "wrapped parts smaller than this fraction of the largest are dropped (outliers, floaters)"),
      setting<S>("volume.splat_min_opacity", "", [](S& s) -> auto& { return s.volume.splat_min_opacity; }, "0.1", fraction,
                 "splats fainter than this (sigmoid of the logit) give no volume"),
      setting<S>("volume.splat_extent", "", [](S& s) -> auto& { return s.volume.splat_extent; }, "2", FieldRange{0, 5, true, false},
                 "splat ellipsoid half-axes in standard deviations"),
      setting<S>("volume.floater_distance", "", [](S& s) -> auto& { return s.volume.floater_distance; }, "0 = the wrap's alpha",
                 positive_or_auto(), "cloud points and splat centres farther than this from the recovered solid are floaters: not part of the object, unchanged in the output (m)"),
      custom_setting<S>("crop.regions", "--crop", "array of regions", "[]",
                        "point clouds and splats: only the points (Gaussian centres) inside one of these regions, or listed in `crop.indices`, are the object; the others stay unchanged in the output (docs/inputs.md); the flag takes the syntax of `--held`"),
      custom_setting<S>("crop.indices", "", "array of integers", "[]",
                        "point clouds and splats: indices (from 0, in file order) of points that are the object, besides those in `crop.regions`"),
      setting<S>("modes", "--modes", [](S& s) -> auto& { return s.modes; }, "16", at_least(1),
                 "m, the constant mode of a free body included"),
      setting<S>("material.E", "--youngs", [](S& s) -> auto& { return s.material.youngs; }, "1e6", positive(),
                 "Young's modulus (Pa)"),
      setting<S>("material.nu", "--poisson", [](S& s) -> auto& { return s.material.poisson; }, "0.45", poisson_range,
                 "Poisson's ratio"),
      setting<S>("material.rho", "--density", [](S& s) -> auto& { return s.material.density; }, "1000", positive(),
                 "density (kg/m^3)"),
      setting<S>("material.E_property", "", [](S& s) -> auto& { return s.youngs_property; }, "\"\" (none)", any_value(),
                 "point clouds and splats: the PLY vertex property holding each point's E (Pa); every quadrature point takes its nearest point's (docs/config.md)"),
      setting<S>("material.nu_property", "", [](S& s) -> auto& { return s.poisson_property; }, "\"\" (none)", any_value(),
                 "the same for nu"),
      setting<S>("material.rho_property", "", [](S& s) -> auto& { return s.density_property; }, "\"\" (none)", any_value(),
                 "the same for rho (kg/m^3)"),
      custom_setting<S>("material_overrides", "", "array of objects", "[]",
                        "each a `region` with any of `E`, `nu`, `rho`; the last region containing a point wins"),
      setting<S>("kernel.spacing", "--kernel-spacing", [](S& s) -> auto& { return s.kernel_spacing; },
                 "0 = (enclosed volume / 320)^(1/3)", positive_or_auto(), "h_k (m)"),
      setting<S>("kernel.radius", "--kernel-radius", [](S& s) -> auto& { return s.kernel_radius; }, "2.5", at_least(1),
                 "support radius / h_k; 2 to 3 is usual"),
      setting<S>("kernel.outer_layers", "", [](S& s) -> auto& { return s.kernel_outer_layers; }, "1", between(0, 4),
                 "node layers outside the bounding box"),
      setting<S>("kernel.jitter", "", [](S& s) -> auto& { return s.kernel_jitter; }, "0", between(0, 0.5),
                 "every node moved by a uniform random offset of up to jitter x h_k per axis (irregular placements; docs/robustness.md)"),
      setting<S>("kernel.seed", "", [](S& s) -> auto& { return s.kernel_seed; }, "1", any_value(), "seed of the jitter"),
      setting<S>("kernel.window_sigma", "", [](S& s) -> auto& { return s.window_sigma; }, "0.5", positive(),
                 "Gaussian width of the window / support radius"),
      setting<S>("kernel.max_moment_condition", "", [](S& s) -> auto& { return s.max_moment_condition; }, "1e8",
                 FieldRange{1, std::numeric_limits<double>::infinity(), true}, "refuse worse moment matrices"),
      setting<S>("kernel.drop_underresolved", "", [](S& s) -> auto& { return s.drop_underresolved_kernels; }, "true", any_value(),
                 "leave out nodes whose shape function varies over the body faster than the quadrature resolves (Rayleigh length below h_q / pi; docs/design.md)"),
      setting<S>("quadrature.spacing", "--quad-spacing", [](S& s) -> auto& { return s.quad_spacing; },
                 "0 = h_k / 4, halved (at most twice) while spurious zero modes remain", positive_or_auto(), "h_q (m)"),
      setting<S>("quadrature.cross_samples", "", [](S& s) -> auto& { return s.quad_cross_samples; }, "4", between(1, 64),
                 "sub-lines per cell side for partial cells"),
      custom_setting<S>("boundary.held", "--held", "array of regions", "[]",
                        "held regions of boundary-aware modes (docs/design.md); the flag takes `box:X0,Y0,Z0,X1,Y1,Z1`, `sphere:CX,CY,CZ,R` or `halfspace:NX,NY,NZ,D`"),
      custom_setting<S>("boundary.driven", "--driven", "array of regions", "[]",
                        "driven regions: each gets a handle with weight 1 on it; the flag takes the syntax of `--held`"),
      setting<S>("boundary.blend_width", "--blend-width", [](S& s) -> auto& { return s.blend_width; }, "0 = h_k", positive_or_auto(),
                 "delta, the width of the blend to held and driven regions (m)"),
      setting<S>("eigen.solver", "--eigensolver", [](S& s) -> auto& { return s.eigensolver; }, "auto", any_value(),
                 "`auto`: dense below 400 kernels, else ARPACK's shift-invert"),
      setting<S>("eigen.tolerance", "", [](S& s) -> auto& { return s.eigen_tolerance; }, "1e-12", FieldRange{0, 1e-2, true, true},
                 "ARPACK's relative tolerance"),
      setting<S>("eigen.complete_clusters", "--complete-clusters", [](S& s) -> auto& { return s.complete_clusters; }, "false",
                 any_value(), "extend m to the end of a cluster of equal eigenvalues it cuts"),
  };
}
}  // namespace

std::vector<geometry::Region>* region_list(BuildSettings& s, const std::string& key) {
  if (key == "boundary.held") return &s.held_regions;
  if (key == "boundary.driven") return &s.driven_regions;
  if (key == "crop.regions") return &s.volume.crop_regions;
  return nullptr;
}

const std::vector<SettingField<BuildSettings>>& build_settings_table() {
  static const std::vector<F> table = make_table();
  return table;
}

void validate(const BuildSettings& s) {
  // every ranged field through its own setter: the one check of each range
  for (const auto& f : build_settings_table()) {
    if (!f.set) continue;
    BuildSettings probe;
    f.set(probe, f.get(s));
  }
  for (size_t i = 0; i < s.material_overrides.size(); ++i) {
    material::Material m = s.material;
    const auto& o = s.material_overrides[i];
    if (o.youngs) m.youngs = *o.youngs;
    if (o.poisson) m.poisson = *o.poisson;
    if (o.density) m.density = *o.density;
    material::validate(m, "material_overrides[" + std::to_string(i) + "]");
  }
}

}  // namespace freeform::modes
