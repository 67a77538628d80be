#pragma once
// The whole build as one call: the skinning modes (modes/build_modes.hpp) and the dynamics
// cubature fitted for them (sim/fitted_cubature.hpp), everything a mode file holds. ffbuild is
// this call and io::write_mode_file; an engine that builds its own objects calls it too.
#include "freeform/modes/build_modes.hpp"

namespace freeform::pipeline {

/// Builds the modes of settings.input and, unless settings.fit_cubature is false, fits and
/// stores their cubature (ModeSet::cubature, its time under timings "cubature"). A fit that
/// misses fresh poses is a warning in the log and in ModeSet::warnings.
modes::ModeSet build(const modes::BuildSettings& settings);

}  // namespace freeform::pipeline
