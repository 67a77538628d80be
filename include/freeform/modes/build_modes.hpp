#pragma once
// The whole "training" stage as one library call (ffbuild is a thin CLI around it):
// geometry -> grid quadrature -> materials -> RKPM kernels and basis -> Hw, M ->
// generalized eigenproblem -> skinning weights (+ driven handles for boundary-aware modes).
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "freeform/geometry/solid.hpp"
#include "freeform/material/material_samples.hpp"
#include "freeform/modes/build_settings.hpp"
#include "freeform/modes/mode_set.hpp"
#include "freeform/modes/skinning_basis.hpp"

namespace freeform::modes {

/// Turns settings.input into a solid: "box:5x1x1" or a closed mesh file.
std::unique_ptr<geometry::Solid> make_solid(const std::string& input);
/// True for "box:..." inputs (primitives, no file).
bool is_primitive(const std::string& input);

/// Checks settings and fills the automatic values for `solid`. Throws freeform::Error naming the
/// option to change.
BuildSettings resolve(const BuildSettings& settings, const geometry::Solid& solid);

/// Runs the pipeline. Logs each stage with its time through freeform::logger(). With
/// `at_quadrature`, also returns every handle's weights and gradients at the quadrature points,
/// combined from the basis the build has there anyway (what the cubature fit integrates; the same
/// to the bit as SkinningBasis::evaluate at those points, without its 0.2 s on the beam at m = 32).
ModeSet build_modes(const BuildSettings& settings, HandleWeights* at_quadrature = nullptr);
/// The build over `solid`; `samples` (optional) gives materials measured at points
/// (material/material_samples.hpp).
ModeSet build_modes(const BuildSettings& settings, const geometry::Solid& solid, HandleWeights* at_quadrature = nullptr,
                    const material::MaterialSamples* samples = nullptr);

}  // namespace freeform::modes
