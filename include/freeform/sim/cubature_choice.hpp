#pragma once
// Which rule integrates a simulator's elastic energy (SimulatorOptions::cubature):
//   - "fitted": the mode file's stored rule when it was fitted for these modes and settings,
//     else a fresh fit (fitted_cubature.hpp);
//   - "grid": the quadrature grid coarsened to about `cubature_points` (cubature.hpp);
//   - "full": the quadrature itself;
//   - "auto": fitted for dynamics; for static solves the full quadrature (accuracy runs), each
//     load step started on the stored fitted rule when the file has a sound one for these modes
//     (docs/simulation.md, "Static solves with a stored rule").
// A poor fitted rule is said, and "auto" replaces a broken one (over a fifth of the forces
// missed) by the full quadrature.
#include <string>
#include <vector>

#include "freeform/core/option_names.hpp"
#include "freeform/modes/mode_set.hpp"
#include "freeform/sim/cubature.hpp"
#include "freeform/sim/fitted_cubature.hpp"

namespace freeform::sim {

enum class CubatureMethod { Auto, Fitted, Grid, Full };

struct CubatureRequest {
  CubatureMethod method = CubatureMethod::Auto;
  long points = 0;              ///< grid: wanted size (0: coarsened 3x per axis); fitted: at most this many (0: 40 per handle)
  CubatureFitSettings fit;
  bool is_static = false;
};

struct CubatureChoice {
  Cubature rule;             ///< the objective's
  CubatureFitReport report;  ///< how the fitted rule came out (points == 0 when not fitted)
  Cubature static_start;     ///< the stored rule static load steps start on (empty: none)
  std::vector<std::string> notes;  ///< warnings, also logged
};

/// The rule for the first `m` modes of `ms` (quad_material: one law per quadrature point).
/// Throws on a negative size.
CubatureChoice choose_cubature(const modes::ModeSet& ms, long m, const std::vector<NeoHookean>& quad_material,
                               const CubatureRequest& request);

}  // namespace freeform::sim

template <>
struct freeform::OptionNames<freeform::sim::CubatureMethod> {
  using E = sim::CubatureMethod;
  static constexpr std::array<std::pair<E, const char*>, 4> names{
      {{E::Auto, "auto"}, {E::Fitted, "fitted"}, {E::Grid, "grid"}, {E::Full, "full"}}};
};
