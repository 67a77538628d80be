#pragma once
// The reduced space enlarged for an a-posteriori error estimate (sim/error_estimate.hpp): the
// first m eigenmodes of a mode file followed by more eigenmodes, from the file's build run again
// for more modes, on the same kernels (then the next modes of the same eigenproblem) or on
// kernels a factor finer over the same quadrature (then that build's first modes, an appended
// basis: skinning_basis.hpp). Either way the enlarged space contains the reduced one exactly
// (its first m weights are the file's), so the reduced answer is a state of it.
#include "freeform/modes/mode_set.hpp"

namespace freeform::modes {

/// Throws freeform::Error, saying what to do, when the file's input is not where ffbuild read it
/// (a primitive needs nothing): the rebuild needs it.
void require_rebuildable(const ModeSet& file);

/// The file's build again (its input and resolved settings, the same quadrature) for `modes`
/// eigenmodes, with the kernel spacing divided by `refinement` (1: the same kernels), without
/// the cubature fit. Throws freeform::Error when the input is missing or changed since the file
/// was built (its hash), or when the rebuild does not reproduce the file's quadrature (and, at
/// refinement 1, its kernels).
ModeSet rebuild_with_modes(const ModeSet& file, long modes, double refinement = 1);

/// The first `m` modes of `file`, then total - m more of `more` (a rebuild of the file): its
/// modes m .. total-1 when it has the file's kernels, its first total - m on finer ones. The
/// file's driven handles, quadrature and materials; no stored cubature; the pressure space of
/// the default degree for `total` modes.
ModeSet enlarged_mode_set(const ModeSet& file, long m, const ModeSet& more, long total);

}  // namespace freeform::modes
