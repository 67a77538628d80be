// Definitions behind sim/terms/ground_contact_term.hpp.
#include "freeform/sim/terms/ground_contact_term.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <sstream>

#include "freeform/core/error.hpp"
#include "freeform/sim/terms/contact_barrier.hpp"

namespace freeform::sim {

using contact::barrier;
using contact::barrier_curvature;
using contact::barrier_slope;

GroundContactTerm::GroundContactTerm(const GroundContact& contact, SkinnedPoints samples, const HandleMatrix& Z)
    : contact_(contact), samples_(std::move(samples)) {
  require(contact.normal.allFinite() && contact.normal.norm() > 0, "the ground normal must be nonzero");
  require(std::isfinite(contact.offset), "the ground offset must be finite");
  require(contact.stiffness > 0 && std::isfinite(contact.stiffness), "the contact stiffness must be positive");
  require(contact.distance > 0 && std::isfinite(contact.distance), "the contact distance must be positive");
  require(contact.friction >= 0 && std::isfinite(contact.friction), "the friction coefficient must be >= 0");
  require(contact.friction == 0 || contact.slip_velocity > 0, "friction needs a positive slip velocity");
  require(samples_.size() > 0, "ground contact needs at least one surface sample");
  n_ = contact.normal.normalized();
  c_ = contact.offset / contact.normal.norm();
  // two tangent directions orthonormal to n
  const Eigen::Vector3d helper = std::abs(n_.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  tangents_.col(0) = n_.cross(helper).normalized();
  tangents_.col(1) = n_.cross(tangents_.col(0));
  weight_ = 1.0 / double(samples_.size());
  rest_gaps_ = samples_.rest * n_ - VectorX::Constant(samples_.size(), c_);
  for (long i = 0; i < samples_.size(); ++i) {
    const Eigen::Vector3d x = samples_.position(Z, i);
    const double gap = n_.dot(x) - c_;
    if (!(gap > 0)) {
      std::ostringstream msg;
      msg << "the object starts " << (gap < 0 ? "below" : "on") << " the ground: its surface point (" << x.x() << ", "
          << x.y() << ", " << x.z() << ") is " << -gap << " m below the plane n . x >= " << c_
          << "; move the object or the ground (contact needs a positive gap at the start)";
      throw Error(msg.str());
    }
  }
  begin_step(Z, 0);
}

void GroundContactTerm::begin_step(const HandleMatrix& Z, double time_step) {
  start_ = samples_.positions(Z);
  eps_ = contact_.friction > 0 ? contact_.slip_velocity * time_step : 0;
  lagged_normal_.setZero(samples_.size());
  for (long i = 0; i < samples_.size(); ++i) {
    const double d = n_.dot(start_.row(i).transpose()) - c_;
    if (d > 0 && d < contact_.distance)
      lagged_normal_(i) = -contact_.stiffness * weight_ * barrier_slope(d, contact_.distance);
  }
}

bool GroundContactTerm::sample_terms(long i, const Eigen::Vector3d& x, double& energy, Eigen::Vector3d& gradient_x,
                                     Eigen::Matrix3d* coefficient, bool friction_bound) const {
  const double dh = contact_.distance;
  const double d = n_.dot(x) - c_;
  if (!(d > 0)) {
    energy = std::numeric_limits<double>::infinity();
    return false;
  }
  const bool touching = d < dh;
  const bool rubbing = eps_ > 0 && lagged_normal_(i) > 0;
  if (!touching && !rubbing) return false;
  energy = 0;
  gradient_x.setZero();
  if (coefficient) coefficient->setZero();
  if (touching) {
    const double kw = contact_.stiffness * weight_;
    energy += kw * barrier(d, dh);
    gradient_x += kw * barrier_slope(d, dh) * n_;
    if (coefficient) *coefficient += kw * barrier_curvature(d, dh) * (n_ * n_.transpose());
  }
  if (rubbing) {
    const double scale = contact_.friction * lagged_normal_(i);
    const Eigen::Vector2d u = tangents_.transpose() * (x - start_.row(i).transpose());
    const contact::SlipPotential f = contact::slip_potential(u, eps_, friction_bound);
    energy += scale * f.value;
    gradient_x += scale * (tangents_ * f.gradient);
    if (coefficient) *coefficient += scale * (tangents_ * f.hessian * tangents_.transpose());
  }
  return true;
}

double GroundContactTerm::evaluate(const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian, bool friction_bound) const {
  const long N4 = samples_.a.rows();
  // the gaps of all samples in one product (n^T Z a); positions, in one product too, only of the
  // samples that touch (gap below dhat) or rub (friction from the step's start)
  const VectorX d = gaps(Z);
  std::vector<long> near;
  for (long i = 0; i < samples_.size(); ++i) {
    if (!(d(i) > 0)) return std::numeric_limits<double>::infinity();
    if (d(i) < contact_.distance || (eps_ > 0 && lagged_normal_(i) > 0)) near.push_back(i);
  }
  if (near.empty()) return 0;
  const long k = long(near.size());
  MatrixX A(N4, k);
  for (long j = 0; j < k; ++j) A.col(j) = samples_.a.col(near[size_t(j)]);
  const Eigen::Matrix<double, 3, Eigen::Dynamic> displacement = Z * A;
  double E = 0;
  std::vector<Eigen::Vector3d> grads(size_t(k), Eigen::Vector3d::Zero());
  std::vector<Eigen::Matrix3d> coefs(hessian ? size_t(k) : 0, Eigen::Matrix3d::Zero());
  for (long j = 0; j < k; ++j) {
    const long i = near[size_t(j)];
    double e = 0;
    const Eigen::Vector3d x = samples_.rest.row(i).transpose() + displacement.col(j);
    if (sample_terms(i, x, e, grads[size_t(j)], hessian ? &coefs[size_t(j)] : nullptr, friction_bound)) E += e;
  }
  contact::add_sample_terms(A, grads, coefs, gradient, hessian);
  return E;
}

double GroundContactTerm::max_step(const HandleMatrix& Z, const HandleMatrix& D) const {
  double alpha = 1;
  const Eigen::RowVectorXd approach = -(n_.transpose() * D) * samples_.a;  // gap lost per unit step
  const VectorX d = gaps(Z);
  for (long i = 0; i < samples_.size(); ++i)
    if (approach(i) > 0) {
      // a tenth of the gap kept, as contact::floor_gap, of the gap itself also beyond dhat
      const double kept = std::max(contact::kKeptGap * d(i), contact::floor_gap(d(i), contact_.distance));
      alpha = std::min(alpha, (d(i) - kept) / approach(i));
    }
  return alpha;
}

Eigen::Vector3d GroundContactTerm::force(const HandleMatrix& Z) const {
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  const Points X = samples_.positions(Z);
  for (long i = 0; i < samples_.size(); ++i) {
    double e = 0;
    Eigen::Vector3d g;
    if (sample_terms(i, X.row(i).transpose(), e, g, nullptr)) total -= g;
  }
  return total;
}

double GroundContactTerm::lowest_gap(const HandleMatrix& Z) const {
  return gaps(Z).minCoeff();
}

VectorX GroundContactTerm::gaps(const HandleMatrix& Z) const {
  return rest_gaps_ + ((n_.transpose() * Z) * samples_.a).transpose();
}

}  // namespace freeform::sim
