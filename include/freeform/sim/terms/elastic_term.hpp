#pragma once
// The elastic energy of the reduced model over one cubature rule (METHOD.md section 5):
//   E(Z) = sum_p w_p Psi_p(F_p),   F_p = I + Z B_p   (reduced_model.hpp),
// Psi_p the stable Neo-Hookean law of point p (neo_hookean.hpp). With a pressure space set
// (locking-free volumetric term, docs/locking.md) the volumetric part is projected instead:
//   E(Z) = sum_p w_p Psi_dev,p(F_p) + 1/2 sum_p w_p lambda_p (pi_p - 1)^2,
//   pi = Phi G^-1 Phi^T W J,  G = Phi^T W Phi,
// Psi_dev the same law with lambda = 0, J_p = det F_p, Phi (P x K) the pressure functions at the
// rule's points and W = diag(w). value(), gradient (3 x 4n, the layout of Z) and Hessian (12n x
// 12n, block (r, r') = d^2 E / dZ_r dZ_r') are exact; the Hessian can instead be projected to
// positive semi-definite point by point.
//
// A simulator holds one term per rule it integrates with: the rule of its objective, and for
// static solves a fitted rule whose Hessian preconditions the full quadrature's (simulator.hpp).
#include <optional>
#include <vector>

#include <Eigen/Cholesky>

#include "freeform/modes/pressure_space.hpp"
#include "freeform/modes/skinning_basis.hpp"
#include "freeform/sim/cubature.hpp"
#include "freeform/sim/neo_hookean.hpp"
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim {

class ElasticTerm {
public:
  ElasticTerm() = default;
  /// `rule` with one material per rule point, the basis's first `m` modes (and its driven
  /// handles) evaluated at the rule's points with gradients. Throws on a negative weight.
  ElasticTerm(const Cubature& rule, std::vector<NeoHookean> material, const modes::SkinningBasis& basis, long m);

  /// Projects the volumetric part onto `pressure` from now on. Throws when the rule's points do
  /// not resolve the space (G singular), naming the settings to change.
  void set_pressure_space(const modes::PressureSpace& pressure);

  /// E(Z); with `gradient`, dE/dZ (3 x 4n); with `hessian`, d^2 E/dz^2 (12n x 12n), projected per
  /// point when `project`.
  double evaluate(const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian, bool project) const;

  bool empty() const { return rule_.size() == 0; }
  const Cubature& rule() const { return rule_; }
  const SkinnedPoints& points() const { return points_; }  ///< a and B at the rule's points
  const std::vector<NeoHookean>& material() const { return material_; }
  bool projected_volume() const { return !pressure_.empty(); }
  const modes::PressureSpace& pressure_space() const { return pressure_; }

private:
  static constexpr long kChunk = 4096;  ///< points per parallel chunk of evaluate()
  void generic_hessian(const std::vector<Mat9>& hessians, MatrixX& H) const;
  void structured_hessian(const std::vector<Mat3>& Fs, const std::vector<Mat3>& cofs, const VectorX& beta,
                          const VectorX& c, MatrixX& H) const;

  Cubature rule_;
  SkinnedPoints points_;
  std::vector<NeoHookean> material_;
  long N4_ = 0;
  MatrixX hessian_mu_;  // 4n x 4n, sum_p w_p mu_p B_p B_p^T: the constant part of the Hessian
  // projected volumetric term, set when pressure_ is not empty
  modes::PressureSpace pressure_;
  std::vector<NeoHookean> deviatoric_;
  MatrixX phi_;         // P x K
  MatrixX GinvPhiT_;    // K x P
  MatrixX A_vol_;       // K x K, Phi^T diag(w lambda) Phi
  VectorX lambda_;      // P
  // optional: a default-constructed LDLT leaves its status uninitialised, and moving a term
  // without a pressure space copied it (UndefinedBehaviorSanitizer: invalid ComputationInfo)
  std::optional<Eigen::LDLT<MatrixX>> G_ldlt_;
};

}  // namespace freeform::sim
