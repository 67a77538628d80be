// Definitions behind sim/newton_solver.hpp.
#include "freeform/sim/newton_solver.hpp"

#include "freeform/core/log.hpp"

#include <cmath>
#include <sstream>

namespace freeform::sim {

namespace {
// The Hessian's coordinates are Z's rows in turn: y[r * N4 + c] = G(r, c).
VectorX as_vector(const HandleMatrix& G) {
  VectorX y(G.size());
  for (long r = 0; r < 3; ++r) y.segment(r * G.cols(), G.cols()) = G.row(r).transpose();
  return y;
}

HandleMatrix as_matrix(const VectorX& y, long N4) {
  HandleMatrix G(3, N4);
  for (long r = 0; r < 3; ++r) G.row(r) = y.segment(r * N4, N4).transpose();
  return G;
}

/// Zeroes the entries of the fixed coordinates.
void zero_fixed(HandleMatrix& M, const std::vector<char>& fixed) {
  const long cols = M.cols();
  for (size_t i = 0; i < fixed.size(); ++i)
    if (fixed[i]) M(long(i) / cols, long(i) % cols) = 0;
}
}  // namespace

std::string not_converged_message(int iterations, double gradient_norm, double initial_gradient_norm,
                                  const char* budget_setting) {
  std::ostringstream msg;
  msg << "Newton did not converge in " << iterations << " iterations (gradient norm " << gradient_norm << " from "
      << initial_gradient_norm << "); raise " << budget_setting << ", use more load steps or a smaller time step";
  return msg.str();
}

void add_round(StepReport& total, const StepReport& r, bool first) {
  total.iterations += r.iterations;
  total.factorizations += r.factorizations;
  total.watchdog_steps += r.watchdog_steps;
  total.watchdog_accepted += r.watchdog_accepted;
  total.converged = r.converged;
  total.gradient_norm = r.gradient_norm;
  if (first) total.initial_gradient_norm = r.initial_gradient_norm;
  total.energy = r.energy;
  total.elastic_energy = r.elastic_energy;
  total.message = r.message;
  total.energy_history.insert(total.energy_history.end(), r.energy_history.begin(), r.energy_history.end());
}

void NewtonSolver::clear_pairs() {
  qn_s_.clear();
  qn_y_.clear();
  qn_rho_.clear();
}

bool NewtonSolver::refactor(const NewtonObjective& f, const HandleMatrix& Z, StepReport& report) {
  // the exact Hessian first; projected per point if that is not positive definite; then with a
  // small diagonal shift on top
  for (int attempt = 0; attempt < 3; ++attempt) {
    eigen::BlockSparseMatrix H;
    HessianRequest request;
    request.project = attempt >= 1;
    request.model = model_hessian_;
    request.friction_bound = friction_bound_;
    f.hessian(Z, H, request);
    for (size_t i = 0; i < f.fixed.size(); ++i)
      if (f.fixed[i]) H.fix(long(i));
    if (attempt == 2) H.shift_diagonal(1e-8 * H.largest_diagonal());
    const bool factored = factor_.compute(std::move(H));
    ++report.factorizations;
    logger()->debug("newton: Hessian factored{}{}", request.friction_bound ? ", friction's curvature bounded" : "",
                    request.project ? ", projected" : "");
    clear_pairs();
    if (factored) {
      have_factor_ = true;
      factor_bounded_ = friction_bound_;
      return true;
    }
  }
  have_factor_ = false;
  return false;
}

VectorX NewtonSolver::inverse_hessian_times(VectorX q) const {
  // two-loop recursion over the pairs, the kept factorisation as H0
  const size_t k = qn_s_.size();
  std::vector<double> a(k);
  for (size_t i = k; i-- > 0;) {
    a[i] = qn_rho_[i] * qn_s_[i].dot(q);
    q -= a[i] * qn_y_[i];
  }
  VectorX r = factor_.solve(q);
  for (size_t i = 0; i < k; ++i) r += (a[i] - qn_rho_[i] * qn_y_[i].dot(r)) * qn_s_[i];
  return r;
}

void NewtonSolver::remember_step(const HandleMatrix& step, const HandleMatrix& gradient_change) {
  const int keep = settings_.quasi_newton_pairs;
  if (keep <= 0) return;
  VectorX sv = as_vector(step), yv = as_vector(gradient_change);
  const double sy = sv.dot(yv);
  if (!(sy > 1e-12 * sv.norm() * yv.norm())) return;  // no curvature information (or NaN)
  if (int(qn_s_.size()) == keep) {
    qn_s_.erase(qn_s_.begin());
    qn_y_.erase(qn_y_.begin());
    qn_rho_.erase(qn_rho_.begin());
  }
  qn_s_.push_back(std::move(sv));
  qn_y_.push_back(std::move(yv));
  qn_rho_.push_back(1.0 / sy);
}

// Watchdog step (Chamberlain, Powell, Lemarechal and Pedersen 1982; Nocedal and Wright
// section 15.6), tried when the full Newton step D from Z raised the energy. Where part of the
// body is orders of magnitude stiffer than the rest, D turns that part along the tangent of
// its rotation and so stretches it by the square of the angle; the energy rises, and plain
// backtracking then creeps (dozens of short steps, linear convergence). Instead Z + D is
// taken provisionally and one Newton step is made from there, with the Hessian of the stretched
// state; if that lands below E(Z) + Armijo (`bound`), both steps are kept, else nothing
// changes (the factorisation at Z is restored) and the caller backtracks as usual.
bool NewtonSolver::watchdog(const NewtonObjective& f, const HandleMatrix& Z, const HandleMatrix& D, HandleMatrix G_trial,
                            double bound, StepReport& report, HandleMatrix& Z_out, double& E_out, HandleMatrix& G_out) {
  if (!settings_.watchdog || f.in_contact) return false;
  eigen::BlockCholesky factor0 = std::move(factor_);  // refactor() builds a new one
  const bool bounded0 = factor_bounded_;
  const auto s0 = qn_s_, y0 = qn_y_;
  const auto rho0 = qn_rho_;
  const HandleMatrix Z_trial = Z + D;
  const long N4 = Z.cols();
  bool ok = false;
  if (refactor(f, Z_trial, report)) {
    zero_fixed(G_trial, f.fixed);
    HandleMatrix Dw = as_matrix(-factor_.solve(as_vector(G_trial)), N4);
    zero_fixed(Dw, f.fixed);
    HandleMatrix G_watch(3, N4);
    // not across a contact: the watchdog's step is bounded by collision detection as any other
    const double cap = f.max_step ? std::min(1.0, f.max_step(Z_trial, Dw)) : 1.0;
    for (double beta : {1.0, 0.5, 0.25}) {
      const HandleMatrix Zw = Z_trial + (beta * cap) * Dw;
      const double Ew = f.value(Zw, &G_watch);
      if (std::isfinite(Ew) && Ew <= bound) {
        Z_out = Zw;
        E_out = Ew;
        G_out = G_watch;
        ok = true;
        break;
      }
    }
  }
  if (!ok) {
    factor_ = std::move(factor0);
    qn_s_ = s0;
    qn_y_ = y0;
    qn_rho_ = rho0;
    have_factor_ = true;
    factor_bounded_ = bounded0;
  }
  ++report.watchdog_steps;
  if (ok) ++report.watchdog_accepted;
  return ok;
}

StepReport NewtonSolver::minimise(const NewtonObjective& f, HandleMatrix& Z, double tol, bool reuse, int iterations) {
  const int budget = iterations > 0 ? iterations : settings_.max_iterations;
  StepReport report;
  const long N4 = Z.cols();
  model_hessian_ = true;
  friction_bound_ = false;
  if (!reuse) have_factor_ = false;
  HandleMatrix G(3, N4);
  double E = f.value(Z, &G);
  if (!std::isfinite(E)) {
    report.message = "the objective is not finite where the step starts (a prescribed motion pushed the object into "
                     "the ground, or the state holds NaN); check the driven motions and the initial state";
    report.energy = E;
    return report;
  }
  zero_fixed(G, f.fixed);
  report.initial_gradient_norm = G.norm();
  double previous_gnorm = report.initial_gradient_norm;
  bool stale = false;  // the kept factorisation is contracting slowly: refactor unless this is the last step
  // Friction's upper bound (contact::slip_potential) contracts linearly where contacts slide, by
  // a ratio r the moves of successive directions show; a move then leaves about r / (1 - r) of
  // itself still to go, and the tolerance is met when that remainder is below it. Until two
  // moves show r (a bounded factorisation kept from the last call), r is the largest the solver
  // keeps the bound for, kMaxRatio: a body at rest then converges without a step.
  constexpr double kMaxRatio = 0.9;
  double bounded_move = 0;  // the last direction's move with the bound (0: none yet)
  double ratio = -1;        // the contraction of successive bounded moves (< 0: not seen yet)
  bool bound_too_slow = false;
  const auto may_bound = [&] { return f.friction && !friction_bound_ && !bound_too_slow; };
  const auto within_tolerance = [&](double m) {
    if (!factor_bounded_) return m <= tol;
    const double r = ratio < 0 ? kMaxRatio : ratio;
    return m <= tol * std::min(1.0, (1 - r) / r);
  };
  for (int it = 0; it < budget; ++it) {
    bool fresh = !have_factor_;  // the factorisation is of the Hessian at this Z
    if (!have_factor_) {
      if (!refactor(f, Z, report)) {
        report.message = "the Hessian could not be factored (not positive definite even after projection)";
        break;
      }
      stale = false;
    }
    auto direction = [&] {
      HandleMatrix d = as_matrix(-inverse_hessian_times(as_vector(G)), N4);
      zero_fixed(d, f.fixed);
      return d;
    };
    HandleMatrix D = direction();
    double move = f.largest_move(D);
    if (factor_bounded_) {
      ratio = bounded_move > 0 ? move / bounded_move : -1;
      bounded_move = move;
      if (ratio > kMaxRatio) {  // too slow: the exact curvature for the rest of this call
        friction_bound_ = false;
        bound_too_slow = stale = true;
      }
    } else {
      bounded_move = 0;
      ratio = -1;
    }
    if (within_tolerance(move)) {  // converged, whatever the age of the factorisation
      // the last correction is still taken (one solve, no evaluation): a warm start that is
      // already within tolerance (an inertial prediction) would otherwise carry its error on;
      // bounded by collision detection as every step is (a gap can be far below the tolerance)
      Z += (f.max_step ? std::min(1.0, f.max_step(Z, D)) : 1.0) * D;
      if (f.moved) f.moved(Z);
      report.converged = true;
      report.iterations = it;
      break;
    }
    double slope = G.cwiseProduct(D).sum();
    if (stale || (slope >= 0 && reuse)) {  // slow or no descent with a kept Hessian: refactor
      model_hessian_ = false;  // with the objective's own Hessian from now on
      if (!refactor(f, Z, report)) break;
      fresh = true;
      D = direction();
      move = f.largest_move(D);
      slope = G.cwiseProduct(D).sum();
      stale = false;
    }
    // the line search starts at the full step, or where a contact term's collision detection stops it
    const double alpha_start = f.max_step ? std::min(1.0, f.max_step(Z, D)) : 1.0;
    double alpha = alpha_start, E_new = E;
    HandleMatrix Z_new, G_new(3, N4);
    bool accepted = false, gradient_at_new = false, watched = false;
    for (int ls = 0; ls < 40; ++ls) {
      Z_new = Z + alpha * D;
      // the full step is accepted almost always: get its gradient in the same pass
      E_new = f.value(Z_new, ls == 0 ? &G_new : nullptr);
      if (std::isfinite(E_new) && E_new <= E + 1e-4 * alpha * slope) { accepted = true; gradient_at_new = ls == 0; break; }
      if (ls == 0 && alpha_start == 1.0 && fresh && std::isfinite(E_new) && G_new.allFinite() &&
          watchdog(f, Z, D, G_new, E + 1e-4 * slope, report, Z_new, E_new, G_new)) {
        accepted = gradient_at_new = watched = true;
        break;
      }
      alpha *= 0.5;
    }
    if (!accepted) {
      if (reuse && report.factorizations == 0) { have_factor_ = false; continue; }
      if (may_bound()) {  // once more with friction's upper bound
        friction_bound_ = true;
        have_factor_ = false;
        continue;
      }
      // rounding floor: the step no longer changes the energy measurably
      if (std::abs(E_new - E) <= 1e-13 * std::max(1.0, std::abs(E)) && alpha * move <= 1e3 * tol) {
        report.converged = true;
        report.iterations = it + 1;
        break;
      }
      std::ostringstream msg;
      msg << "line search found no decrease at iteration " << it << " (gradient norm " << G.norm()
          << "); try a smaller time step or more load steps";
      report.message = msg.str();
      report.iterations = it + 1;
      break;
    }
    // a step cut back by the line search (not by collision detection) where contacts rub mostly
    // crossed a friction kink (a sliding contact that sticks): the next factorisation takes
    // friction's upper bound, whose steps stop short of the kinks (contact::slip_potential)
    if (may_bound() && alpha < alpha_start) {
      friction_bound_ = true;
      have_factor_ = false;
    }
    const HandleMatrix step = Z_new - Z;
    // a point's move is linear in the step, so a line search's step alpha D moves it alpha times D's
    const double step_move = watched ? f.largest_move(step) : alpha * move;
    logger()->debug("newton {}: energy {:.9g} -> {:.9g}, |g| {:.3e}, step {:.3g} of {:.3g} allowed by contact, move {:.3e} m{}", it, E,
                    E_new, G.norm(), alpha, alpha_start, step_move, watched ? " (watchdog)" : "");
    const HandleMatrix G_old = G;
    Z = Z_new;
    if (f.moved) f.moved(Z);
    E = E_new;
    report.energy_history.push_back(E);
    if (gradient_at_new) G = G_new;
    else f.value(Z, &G);
    zero_fixed(G, f.fixed);
    if (reuse && !watched) remember_step(step, G - G_old);
    const double gnorm = G.norm();
    // keep a reused factorisation only while Newton contracts fast; friction's bound while its
    // full steps are taken (the L-BFGS pairs correct its curvature along them)
    if (!reuse) have_factor_ = false;
    else if (!gradient_at_new || watched || (gnorm > 0.5 * previous_gnorm && !factor_bounded_)) stale = true;
    previous_gnorm = gnorm;
    report.iterations = it + 1;
    if (within_tolerance(step_move)) { report.converged = true; break; }
  }
  if (!report.converged && report.message.empty())
    report.message = not_converged_message(budget, G.norm(), report.initial_gradient_norm);
  report.gradient_norm = G.norm();
  report.energy = E;  // the objective at the final Z, kept up to date by the line search
  return report;
}

}  // namespace freeform::sim
