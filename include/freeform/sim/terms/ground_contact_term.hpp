#pragma once
// Contact with the ground plane {x : n . x >= c}, with Coulomb friction, as in incremental
// potential contact (IPC; Li et al. 2020): sample points x_i = X_i + Z a_i of the surface with
// weights w_i (summing to 1), gaps d_i = n . x_i - c, and
//   E(Z) = kappa sum_i w_i b(d_i) + mu sum_i lambda_i f0(|u_i|),
//   b(d) = -(d - dhat)^2 ln(d / dhat) for 0 < d < dhat, 0 beyond, +infinity at d <= 0,
// so no sample reaches the plane whatever kappa is: the barrier grows without bound as a gap
// closes, and the line search never accepts a step across it (max_step() bounds each Newton
// direction before the search starts). lambda_i = -kappa w_i b'(d_i) is sample i's normal force
// at the start of the time step (lagged, IPC section 5), u_i = P^T (x_i - x_i^start) its
// tangential slip over the step (P: two tangent directions), and f0 the smoothed |u|:
//   f0(y) = -y^3 / (3 eps^2) + y^2 / eps + eps / 3 for y < eps,  y beyond,   eps = v_slip h,
// so a sample sticks (slips slower than v_slip) while its tangential force stays below
// mu lambda_i, and slides with the force mu lambda_i against its slip otherwise. Each sample's
// Hessian is c_i (x) a_i a_i^T with c_i positive semi-definite (barrier: kappa w_i b'' n n^T;
// friction: IPC's form, PSD by construction), summed with one product per coefficient pair.
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim {

struct GroundContact {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();  ///< any length, nonzero
  double offset = 0;            ///< c of n . x >= c, for n as given (scaled with it)
  double stiffness = 0;         ///< kappa (N/m over all samples together)
  double distance = 0;          ///< dhat (m): gaps below it are pushed apart
  double friction = 0;          ///< mu (0: frictionless)
  double slip_velocity = 0;     ///< v_slip (m/s): slower tangential motion counts as sticking
};

class GroundContactTerm {
public:
  GroundContactTerm() = default;
  /// Throws when a setting is out of range or a sample starts at or below the plane (`rest`
  /// positions at the state Z), naming the sample's position.
  GroundContactTerm(const GroundContact& contact, SkinnedPoints samples, const HandleMatrix& Z);

  /// Lags the normal forces and the slip origin to the state Z (the start of a time step, of
  /// length `time_step`; 0: no friction, as in static solves).
  void begin_step(const HandleMatrix& Z, double time_step);

  /// E(Z) (+infinity when a sample is at or below the plane); adds the gradient and Hessian when
  /// given, friction's curvature from its quadratic upper bound when `friction_bound`
  /// (contact::slip_potential).
  double evaluate(const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian, bool friction_bound = false) const;

  /// The largest fraction (<= 1) of the change D from Z that keeps every gap above a tenth of
  /// what it is (point-to-plane continuous collision detection: gaps are linear along D).
  double max_step(const HandleMatrix& Z, const HandleMatrix& D) const;

  /// The total force on the object from the ground at Z: normal (barrier) and friction (N).
  Eigen::Vector3d force(const HandleMatrix& Z) const;
  /// The smallest gap at Z (m).
  double lowest_gap(const HandleMatrix& Z) const;

  bool active() const { return samples_.size() > 0; }
  /// A sample was within dhat of the plane at the step's start (begin_step).
  bool touching() const { return (lagged_normal_.array() > 0).any(); }
  /// A sample touching at the step's start has friction this step.
  bool rubbing() const { return eps_ > 0 && touching(); }
  const GroundContact& settings() const { return contact_; }

private:
  /// Per sample: the force on it (3-vector) and the Hessian coefficient c_i (3 x 3); false
  /// when the sample touches nothing. Returns +infinity energy through `energy` at d <= 0.
  bool sample_terms(long i, const Eigen::Vector3d& x, double& energy, Eigen::Vector3d& force,
                    Eigen::Matrix3d* coefficient, bool friction_bound = false) const;

  /// n . x_i - c for every sample at Z (one product).
  VectorX gaps(const HandleMatrix& Z) const;

  GroundContact contact_;
  Eigen::Vector3d n_ = Eigen::Vector3d::UnitY();
  double c_ = 0;
  Eigen::Matrix<double, 3, 2> tangents_;
  SkinnedPoints samples_;
  double weight_ = 0;       // w_i, the same for every sample: 1 / N
  VectorX rest_gaps_;       // n . X_i - c
  double eps_ = 0;          // v_slip h of the current step (0: no friction)
  VectorX lagged_normal_;   // lambda_i at the step's start
  Points start_;            // x_i at the step's start
};

}  // namespace freeform::sim
