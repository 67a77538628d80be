#pragma once
// The reduced space enlarged for an a-posteriori error estimate (sim/error_estimate.hpp): the
// first m eigenmodes of a mode file followed by the next eigenmodes of the same eigenproblem,
// the file's build run again for more modes. The enlarged space contains the reduced one exactly
// (its first m coefficient columns are the file's), so the reduced answer is a state of it.
#include "freeform/modes/mode_set.hpp"

namespace freeform::modes {

/// The file's build again (its input and resolved settings) for `modes` eigenmodes, without the
/// cubature fit. Throws freeform::Error when the input is missing or changed since the file was
/// built (its hash), or when the rebuild does not reproduce the file's quadrature and kernels.
ModeSet rebuild_with_modes(const ModeSet& file, long modes);

/// The first `m` modes of `file`, then the modes m .. total-1 of `more` (a rebuild of the file
/// with at least `total` modes), with the file's driven handles, quadrature and materials; no
/// stored cubature; the pressure space of the default degree for `total` modes.
ModeSet enlarged_mode_set(const ModeSet& file, long m, const ModeSet& more, long total);

}  // namespace freeform::modes
