#pragma once
// Optimised cubature for the reduced elastic energy (An, Kim and James 2008, "Optimizing
// cubature for efficient integration of subspace deformations"): a few quadrature points and
// non-negative weights, fitted so that the reduced forces (and energies) they integrate match
// the full quadrature's on a set of training poses.
//
// Training poses: the reduced rest stiffness K and mass M (over the candidate points) give
// generalised eigenpairs K v = lambda M v; a pose is either one low eigenvector or a Gaussian
// draw z = sum_k xi_k v_k / sqrt(lambda_k) (the natural spread of the subspace's motion: soft
// directions large, stiff ones small), scaled so the largest displacement is between 1% and
// `amplitude` x L (log-spaced over the poses, so small and large deformations both count).
// Rigid null directions are skipped: Neo-Hookean forces are equivariant under rotation, so the
// fit holds for rotated poses as well.
//
// Fit: one column per candidate quadrature point (a seeded spread subset of at most
// `candidates`). Forces are compared in the metric of the displacement error they cause,
// df^T K^+ df: per pose, rows v_k . f / sqrt(lambda_k) of the reduced force f = sum vec(P B^T)
// for the 96 softest elastic directions k (the block scaled to unit norm), then its energy
// (scaled); one last row is the volume. The target is the same rows summed with the full
// quadrature's volumes. greedy_nnls (nnls.hpp) picks points until the relative residual is
// below `tolerance`; a rule that then misses as many fresh poses (another seed) by over 3x the
// tolerance was fitted to its poses, not the subspace, and the same greedy fit continues to a
// tighter tolerance (simulation.md).
#include <string>
#include <vector>

#include "freeform/modes/mode_set.hpp"
#include "freeform/modes/skinning_basis.hpp"
#include "freeform/sim/cubature.hpp"
#include "freeform/sim/neo_hookean.hpp"

namespace freeform::sim {

struct CubatureFitSettings {
  double tolerance = 5e-3;  ///< relative residual of the training forces (docs/simulation.md: the beam tip within 1e-3 L of the full quadrature)
  long max_points = 0;      ///< cap on the points (0: 40 per handle)
  long candidates = 3000;   ///< candidate quadrature points
  int poses = 0;            ///< training poses (0: about 6000 rows of projected forces, 16 to 32)
  double amplitude = 0.3;   ///< largest training displacement, fraction of the object's size L
  unsigned seed = 1;

  bool operator==(const CubatureFitSettings& o) const {
    return tolerance == o.tolerance && max_points == o.max_points && candidates == o.candidates && poses == o.poses &&
           amplitude == o.amplitude && seed == o.seed;
  }
};

struct CubatureFitReport {
  long points = 0;
  int poses = 0;
  long candidates = 0;
  double training_residual = 1;    ///< relative, on the fitted poses
  double validation_residual = 1;  ///< relative, on as many fresh poses (another seed)
  double seconds = 0;
  bool from_mode_file = false;     ///< taken from the mode file's /cubature, not fitted at load
  bool full_quadrature = false;    ///< the fit wanted over a quarter of the points: the quadrature is used instead
};

/// The quadrature (points, volumes, density, per-point material) and the basis with m modes
/// (plus the file's driven handles). `length` is L. Throws on empty input. When the fitted rule
/// would keep more than a quarter of the quadrature points (small bodies), returns the
/// quadrature itself (report->full_quadrature): about as fast per step, and exact.
/// `at_points`, when given, holds the basis's weights and gradients at X (modes::build_modes
/// returns them for its quadrature), so that the fit does not evaluate the basis again.
Cubature fit_cubature(const Points& X, const VectorX& volumes, const VectorX& density,
                      const std::vector<NeoHookean>& material, const modes::SkinningBasis& basis, long m,
                      double length, const CubatureFitSettings& settings, CubatureFitReport* report = nullptr,
                      const modes::HandleWeights* at_points = nullptr);

/// The per-point materials of a mode set's quadrature.
std::vector<NeoHookean> quadrature_materials(const modes::ModeSet& ms);

/// Fits the cubature for all of the mode set's modes and driven handles with the default
/// settings and stores it in ms.cubature (ffbuild does, so ffsim need not fit at every start).
/// `at_quadrature`: the weights at the quadrature points, as fit_cubature's `at_points`.
CubatureFitReport store_fitted_cubature(modes::ModeSet& ms, const modes::HandleWeights* at_quadrature = nullptr);

/// "" when the rule integrates fresh poses' forces to within 10x the fit's tolerance; otherwise
/// what went wrong and what to change (ffbuild and ffsim print it as a warning: a rule that
/// stagnated -- 45 points at 0.87 on a sparse point cloud's wrap -- gives wrong dynamics, not an error).
std::string cubature_fit_warning(const CubatureFitReport& report, double tolerance);

}  // namespace freeform::sim
