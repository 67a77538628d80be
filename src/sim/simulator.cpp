#include "freeform/sim/simulator.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <sstream>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/modes/pressure_space.hpp"
#include "freeform/sim/terms/elastic_term.hpp"

namespace freeform::sim {

namespace {
bool same_region(const geometry::Region& a, const geometry::Region& b, double tol) {
  return a.kind == b.kind && (a.a - b.a).norm() <= tol && (a.b - b.b).norm() <= tol && std::abs(a.scalar - b.scalar) <= tol;
}

/// Points of the quadrature inside `region`, as (indices).
std::vector<long> points_in(const Points& X, const geometry::Region& region) {
  std::vector<long> out;
  for (long q = 0; q < X.rows(); ++q)
    if (region.contains(X.row(q).transpose())) out.push_back(q);
  return out;
}

struct Penalty {
  SkinnedPoints points;  // a only
  VectorX stiffness;     // per point (N/m)
  MatrixX S;             // sum k a a^T (4n x 4n)
  RigidMotion motion;
  bool explicit_target = false;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

struct Driven {
  long handle = 0;  // column block 4 * handle of Z
  RigidMotion motion;
  bool explicit_target = false;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

/// The fitted rule a mode file stores (/cubature) as a cubature over its quadrature points.
Cubature stored_fitted_rule(const modes::ModeSet& ms, const Points& quad_points) {
  Cubature c;
  c.coarsening = 0;
  c.fitted = true;
  c.source = ms.cubature.source;
  c.weights = ms.cubature.weights;
  c.positions.resize(long(c.source.size()), 3);
  for (size_t i = 0; i < c.source.size(); ++i) c.positions.row(long(i)) = quad_points.row(c.source[i]);
  return c;
}

struct Ground {
  bool active = false;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();
  double offset = 0;
  SkinnedPoints samples;
  double stiffness = 0;
};
}  // namespace

struct Simulator::Impl {
  modes::SkinningBasis basis;
  Points quad_points;
  Eigen::RowVectorXd weight_bound;  // max |W_j| over the quadrature points, per handle
  VectorX quad_volumes, quad_density;
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> quad_lame;
  double length = 1, quad_spacing = 1;
  long m = 0, n = 0, N4 = 0;
  SimulatorOptions options;

  Cubature cubature;
  CubatureFitReport cubature_report;
  ElasticTerm elastic;  // the objective's elastic energy over `cubature`
  // Static solves with cubature "auto" and a fitted rule in the mode file: the elastic term over
  // that rule, whose Newton solve starts each load step and whose Hessian then preconditions
  // the full quadrature's (solve_static)
  ElasticTerm fitted_start;
  HandleMatrix static_correction;     // full quadrature's answer minus the fitted rule's, last load step
  double static_correction_load = 0;  // at this load fraction
  const ElasticTerm* objective_term = nullptr;  // the elastic term Newton minimises (null: `elastic`)
  const ElasticTerm* hessian_term = nullptr;    // the one whose Hessian it factors (null: the objective's)
  modes::PressureSpace stored_pressure;  // the mode file's (/pressure), empty in older files
  long stored_pressure_modes = 0;        // the file's m, for which /pressure has the default degree
  MatrixX mass;       // M_A
  VectorX gravity_moment;  // sum rho V a_q
  HandleMatrix pull_term;  // sum f_i a_i^T (3 x 4n), at load fraction 1
  HandleMatrix point_force_term;  // sum f_i a_i^T of set_point_forces (3 x 4n), not scaled by the load
  std::vector<Simulator::EnergyTerm> engine_terms;
  std::vector<Penalty> penalties;
  std::vector<Driven> driven;
  std::vector<char> driven_handle_claimed;
  Ground ground;
  std::vector<std::string> notes;

  HandleMatrix Z, V, Z_tilde;
  HandleMatrix V_previous;  // the velocity a step before, for the warm start's acceleration
  double time = 0;
  double load = 1;       // current load fraction (static) or 1
  bool inertia = true;

  Eigen::LLT<MatrixX> factor;
  bool have_factor = false;
  // L-BFGS corrections to a kept factorisation (dynamics): the (s, y) pairs of the Newton steps
  // taken since it was computed, oldest first (Nocedal and Wright, algorithm 7.4, with H0 the
  // kept Hessian instead of a scaled identity)
  std::vector<VectorX> qn_s, qn_y;
  std::vector<double> qn_rho;

  // ----- objective -----
  /// The objective at Zc: the elastic energy of `term` (default: the objective's own rule) plus
  /// inertia, loads, penalties and the ground.
  double evaluate(const HandleMatrix& Zc, HandleMatrix* grad, MatrixX* hess, bool project, double* elastic_out = nullptr,
                  const ElasticTerm* term = nullptr) const {
    const ElasticTerm& e = term ? *term : objective_term ? *objective_term : elastic;
    const double elastic_energy = e.evaluate(Zc, grad, hess, project);
    if (elastic_out) *elastic_out = elastic_energy;
    double E = elastic_energy;
    // inertia: 1/(2h^2) sum_r (Z - Zt)_r M (Z - Zt)_r^T
    if (inertia) {
      const double ih2 = 1.0 / (options.time_step * options.time_step);
      const HandleMatrix D = Zc - Z_tilde;
      const HandleMatrix DM = D * mass;
      E += 0.5 * ih2 * (DM.cwiseProduct(D)).sum();
      if (grad) *grad += ih2 * DM;
      if (hess)
        for (int r = 0; r < 3; ++r) hess->block(r * N4, r * N4, N4, N4) += ih2 * mass;
    }
    // gravity and pulls: linear
    HandleMatrix L = load * (options.gravity * gravity_moment.transpose() + pull_term) + point_force_term;
    E -= L.cwiseProduct(Zc).sum();
    if (grad) *grad -= L;
    // penalties
    for (const Penalty& pen : penalties) {
      const auto [R, t] = pen.explicit_target ? std::pair{pen.R, pen.t} : pen.motion.at(inertia ? time : load, !inertia);
      for (long i = 0; i < pen.points.size(); ++i) {
        const Eigen::Vector3d X = pen.points.rest.row(i).transpose();
        const Eigen::Vector3d d = X + Zc * pen.points.a.col(i) - (R * X + t);
        E += 0.5 * pen.stiffness(i) * d.squaredNorm();
        if (grad) *grad += pen.stiffness(i) * d * pen.points.a.col(i).transpose();
      }
      if (hess)
        for (int r = 0; r < 3; ++r) hess->block(r * N4, r * N4, N4, N4) += pen.S;
    }
    // ground: one-sided quadratic penalty on the gap
    if (ground.active) {
      for (long i = 0; i < ground.samples.size(); ++i) {
        const Eigen::Vector3d x = ground.samples.position(Zc, i);
        const double gap = ground.normal.dot(x) - ground.offset;
        if (gap >= 0) continue;
        E += 0.5 * ground.stiffness * gap * gap;
        const auto a = ground.samples.a.col(i);
        if (grad) *grad += ground.stiffness * gap * ground.normal * a.transpose();
        if (hess)
          for (int r = 0; r < 3; ++r)
            for (int rr = 0; rr < 3; ++rr)
              hess->block(r * N4, rr * N4, N4, N4).noalias() += ground.stiffness * ground.normal(r) * ground.normal(rr) * a * a.transpose();
      }
    }
    for (const Simulator::EnergyTerm& term : engine_terms) {
      HandleMatrix g;
      if (grad) g.setZero(3, N4);
      E += term(Zc, grad ? &g : nullptr, hess);
      if (grad) *grad += g;
    }
    return E;
  }

  std::vector<char> fixed_mask() const {
    std::vector<char> fixed(size_t(3 * N4), 0);
    for (const Driven& d : driven)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) fixed[size_t(r * N4 + 4 * d.handle + c)] = 1;
    // handles of file-driven regions the scene did not drive stay at rest
    for (long h = m; h < n; ++h)
      if (!driven_handle_claimed[size_t(h - m)])
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 4; ++c) fixed[size_t(r * N4 + 4 * h + c)] = 1;
    return fixed;
  }

  void apply_driven(HandleMatrix& Zc) const {
    for (const Driven& d : driven) {
      const auto [R, t] = d.explicit_target ? std::pair{d.R, d.t} : d.motion.at(inertia ? time : load, !inertia);
      Zc.block<3, 3>(0, 4 * d.handle) = R - Eigen::Matrix3d::Identity();
      Zc.block<3, 1>(0, 4 * d.handle + 3) = t;
    }
    for (long h = m; h < n; ++h)
      if (!driven_handle_claimed[size_t(h - m)]) Zc.middleCols<4>(4 * h).setZero();
  }

  static VectorX as_vector(const HandleMatrix& G) {
    // y[r * N4 + c] = G(r, c)
    VectorX y(G.size());
    for (long r = 0; r < 3; ++r) y.segment(r * G.cols(), G.cols()) = G.row(r).transpose();
    return y;
  }
  static HandleMatrix as_matrix(const VectorX& y, long N4) {
    HandleMatrix G(3, N4);
    for (long r = 0; r < 3; ++r) G.row(r) = y.segment(r * N4, N4).transpose();
    return G;
  }

  bool refactor(const std::vector<char>& fixed, StepReport& report) {
    MatrixX H;
    for (int attempt = 0; attempt < 3; ++attempt) {
      evaluate(Z, nullptr, &H, attempt >= 1, nullptr, hessian_term);
      for (size_t i = 0; i < fixed.size(); ++i)
        if (fixed[i]) {
          H.row(long(i)).setZero();
          H.col(long(i)).setZero();
          H(long(i), long(i)) = 1.0;
        }
      if (attempt == 2) H.diagonal().array() += 1e-8 * H.diagonal().cwiseAbs().maxCoeff();
      factor.compute(H);
      ++report.factorizations;
      qn_s.clear();
      qn_y.clear();
      qn_rho.clear();
      if (factor.info() == Eigen::Success) { have_factor = true; return true; }
    }
    have_factor = false;
    return false;
  }

  /// Zeroes the entries of held and driven handle coefficients (`fixed`, as from fixed_mask()).
  static void zero_fixed(HandleMatrix& M, const std::vector<char>& fixed) {
    const long cols = M.cols();
    for (size_t i = 0; i < fixed.size(); ++i)
      if (fixed[i]) M(long(i) / cols, long(i) % cols) = 0;
  }

  /// H^-1 g for the kept factorisation H0 with the L-BFGS pairs on top (two-loop recursion).
  VectorX inverse_hessian_times(VectorX q) const {
    const size_t k = qn_s.size();
    std::vector<double> a(k);
    for (size_t i = k; i-- > 0;) {
      a[i] = qn_rho[i] * qn_s[i].dot(q);
      q -= a[i] * qn_y[i];
    }
    VectorX r = factor.solve(q);
    for (size_t i = 0; i < k; ++i) r += (a[i] - qn_rho[i] * qn_y[i].dot(r)) * qn_s[i];
    return r;
  }

  void clear_pairs() {
    qn_s.clear();
    qn_y.clear();
    qn_rho.clear();
  }

  /// Adds the pair of a step s with gradient change y when it has positive curvature.
  void remember_step(const HandleMatrix& step, const HandleMatrix& gradient_change) {
    const int keep = options.solver.quasi_newton_pairs;
    if (keep <= 0) return;
    VectorX sv = as_vector(step), yv = as_vector(gradient_change);
    const double sy = sv.dot(yv);
    if (!(sy > 1e-12 * sv.norm() * yv.norm())) return;  // no curvature information (or NaN)
    if (int(qn_s.size()) == keep) {
      qn_s.erase(qn_s.begin());
      qn_y.erase(qn_y.begin());
      qn_rho.erase(qn_rho.begin());
    }
    qn_s.push_back(std::move(sv));
    qn_y.push_back(std::move(yv));
    qn_rho.push_back(1.0 / sy);
  }

  // Watchdog step (Chamberlain, Powell, Lemarechal and Pedersen 1982; Nocedal and Wright
  // section 15.6), tried when the full Newton step D from Z raised the energy. Where part of the
  // body is orders of magnitude stiffer than the rest, D turns that part along the tangent of
  // its rotation and so stretches it by the square of the angle; the energy rises, and plain
  // backtracking then creeps (dozens of short steps, linear convergence). Instead Z + D is
  // taken provisionally and one Newton step is made from there, with the Hessian of the stretched
  // state; if that lands below E(Z) + Armijo (`bound`), both steps are kept, else nothing
  // changes (the factorisation at Z is restored) and the caller backtracks as usual.
  HandleMatrix G_watch;
  bool watchdog(const std::vector<char>& fixed, const HandleMatrix& D, HandleMatrix G_trial, double bound,
                StepReport& report, HandleMatrix& Z_out, double& E_out) {
    if (!options.solver.watchdog) return false;
    const HandleMatrix Z0 = Z;
    const Eigen::LLT<MatrixX> factor0 = factor;
    const auto s0 = qn_s, y0 = qn_y;
    const auto rho0 = qn_rho;
    Z = Z0 + D;
    bool ok = false;
    if (refactor(fixed, report)) {
      zero_fixed(G_trial, fixed);
      HandleMatrix Dw = as_matrix(-factor.solve(as_vector(G_trial)), N4);
      zero_fixed(Dw, fixed);
      G_watch.resize(3, N4);
      for (double beta : {1.0, 0.5, 0.25}) {
        const HandleMatrix Zw = Z + beta * Dw;
        const double Ew = evaluate(Zw, &G_watch, nullptr, false);
        if (std::isfinite(Ew) && Ew <= bound) {
          Z_out = Zw;
          E_out = Ew;
          ok = true;
          break;
        }
      }
    }
    Z = Z0;
    if (!ok) {
      factor = factor0;
      qn_s = s0;
      qn_y = y0;
      qn_rho = rho0;
      have_factor = true;
    }
    ++report.watchdog_steps;
    if (ok) ++report.watchdog_accepted;
    return ok;
  }

  /// Newton on the objective from Z. `tolerance` (relative to L; 0: the solver settings'),
  /// `keep_factor`: keep the first factorisation while it contracts fast, as dynamics does.
  StepReport newton(double tolerance = 0, bool keep_factor = false) {
    StepReport report;
    const std::vector<char> fixed = fixed_mask();
    apply_driven(Z);
    const bool reuse = keep_factor || (inertia && options.solver.reuse_hessian);
    if (!reuse) have_factor = false;
    HandleMatrix G(3, N4);
    double E = evaluate(Z, &G, nullptr, false);
    auto clear_fixed = [&](HandleMatrix& M) { zero_fixed(M, fixed); };
    clear_fixed(G);
    report.initial_gradient_norm = G.norm();
    double previous_gnorm = report.initial_gradient_norm;
    const double relative = tolerance > 0                  ? tolerance
                            : options.solver.tolerance > 0 ? options.solver.tolerance
                                                           : (inertia ? kDynamicTolerance : kStaticTolerance);
    const double tol = relative * length;
    bool stale = false;  // the kept factorisation is contracting slowly: refactor unless this is the last step
    for (int it = 0; it < options.solver.max_iterations; ++it) {
      bool fresh = !have_factor;  // the factorisation is of the Hessian at this Z
      if (!have_factor && !refactor(fixed, report)) {
        report.message = "the Hessian could not be factored (not positive definite even after projection)";
        break;
      }
      auto direction = [&] {
        HandleMatrix d = as_matrix(-inverse_hessian_times(as_vector(G)), N4);
        clear_fixed(d);
        return d;
      };
      HandleMatrix D = direction();
      double move = (D * elastic.points().a).colwise().norm().maxCoeff();
      if (move <= tol) {  // converged, whatever the age of the factorisation
        // the last correction is still taken (one solve, no evaluation): a warm start that is
        // already within tolerance (the predictor in step()) would otherwise carry its error on
        Z += D;
        report.converged = true;
        report.iterations = it;
        break;
      }
      double slope = G.cwiseProduct(D).sum();
      if (stale || (slope >= 0 && reuse)) {  // slow or no descent with a kept Hessian: refactor
        hessian_term = nullptr;  // with the objective's own Hessian from now on
        if (!refactor(fixed, report)) break;
        fresh = true;
        D = direction();
        move = (D * elastic.points().a).colwise().norm().maxCoeff();
        slope = G.cwiseProduct(D).sum();
        stale = false;
      }
      double alpha = 1.0, E_new = E;
      HandleMatrix Z_new, G_new(3, N4);
      bool accepted = false, gradient_at_new = false, watched = false;
      for (int ls = 0; ls < 40; ++ls) {
        Z_new = Z + alpha * D;
        // the full step is accepted almost always: get its gradient in the same pass
        E_new = evaluate(Z_new, ls == 0 ? &G_new : nullptr, nullptr, false);
        if (std::isfinite(E_new) && E_new <= E + 1e-4 * alpha * slope) { accepted = true; gradient_at_new = ls == 0; break; }
        if (ls == 0 && fresh && std::isfinite(E_new) && G_new.allFinite() &&
            watchdog(fixed, D, G_new, E + 1e-4 * slope, report, Z_new, E_new)) {
          accepted = gradient_at_new = watched = true;
          G_new = G_watch;
          break;
        }
        alpha *= 0.5;
      }
      if (!accepted) {
        if (reuse && report.factorizations == 0) { have_factor = false; continue; }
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
      const bool have_gradient = gradient_at_new;
      const HandleMatrix step = Z_new - Z;
      const double step_move = (step * elastic.points().a).colwise().norm().maxCoeff();
      const HandleMatrix G_old = G;
      Z = Z_new;
      E = E_new;
      report.energy_history.push_back(E);
      if (have_gradient) G = G_new;
      else evaluate(Z, &G, nullptr, false);
      clear_fixed(G);
      if (reuse && !watched) remember_step(step, G - G_old);
      const double gnorm = G.norm();
      // keep a reused factorisation only while Newton contracts fast
      if (!reuse) have_factor = false;
      else if (!gradient_at_new || watched || gnorm > 0.5 * previous_gnorm) stale = true;
      previous_gnorm = gnorm;
      report.iterations = it + 1;
      if (step_move <= tol) { report.converged = true; break; }
    }
    if (!report.converged && report.message.empty()) {
      std::ostringstream msg;
      msg << "Newton did not converge in " << options.solver.max_iterations << " iterations (gradient norm "
          << G.norm() << " from " << report.initial_gradient_norm << "); raise solver.max_iterations, use more load steps "
          << "or a smaller time step";
      report.message = msg.str();
    }
    report.gradient_norm = G.norm();
    report.energy = E;  // the objective at the final Z, kept up to date by the line search
    report.elastic_energy = elastic_only(Z);
    return report;
  }

  double kinetic() const { return 0.5 * ((V * mass).cwiseProduct(V)).sum(); }

  double elastic_only(const HandleMatrix& Zc) const {
    double e = 0;
    evaluate(Zc, nullptr, nullptr, false, &e);
    return e;
  }

  /// The pressure space of the locking-free volumetric term (pressure_space.hpp) when the
  /// options ask for it and the material has a volumetric part; empty: pointwise.
  modes::PressureSpace chosen_pressure_space(const Cubature& rule, const std::vector<NeoHookean>& material) const {
    const std::string& mode = options.solver.volumetric;
    require(mode == "auto" || mode == "projected" || mode == "pointwise",
            "volumetric must be auto, projected or pointwise (got '" + mode + "')");
    if (mode == "pointwise") return {};
    // "auto" projects with the full quadrature and with a fitted cubature (which integrates the
    // full quadrature's forces), not with a coarsened grid: that one already under-integrates the
    // energy, and with the projection on top the beam came out too soft at m >= 32
    // (docs/locking.md has the measurements)
    if (mode == "auto" && !rule.fitted && rule.coarsening > 1) return {};
    double lambda_max = 0;
    for (const NeoHookean& nh : material) lambda_max = std::max(lambda_max, nh.lambda);
    if (lambda_max <= 0) return {};  // nu = 0: nothing to project, results identical to pointwise
    const int degree = options.solver.pressure_degree >= 0 ? options.solver.pressure_degree : modes::default_pressure_degree(m);
    // the space ffbuild stored (/pressure) when the run uses the file's m modes and the default
    // degree; otherwise the stored frame with the functions of the degree asked for (and for
    // files written before ffbuild stored it, the same frame computed from the stored quadrature)
    if (!stored_pressure.empty() && m == stored_pressure_modes && options.solver.pressure_degree < 0) return stored_pressure;
    return modes::with_degree(stored_pressure.empty() ? modes::pressure_frame(quad_points, quad_volumes) : stored_pressure, degree);
  }

  /// The elastic term over `rule`, its materials taken from the quadrature points it samples.
  ElasticTerm make_elastic_term(const Cubature& rule, const std::vector<NeoHookean>& quad_material) const {
    std::vector<NeoHookean> material;
    material.reserve(rule.source.size());
    for (long q : rule.source) material.push_back(quad_material[size_t(q)]);
    const modes::PressureSpace space = chosen_pressure_space(rule, material);
    ElasticTerm term(rule, std::move(material), basis, m);
    if (!space.empty()) term.set_pressure_space(space);
    return term;
  }

  /// Penalty springs on the quadrature points in `region`, stiffness factor (lambda + 2 mu) V / h_q^2 each.
  Penalty make_penalty(const geometry::Region& region, const std::string& what) const {
    const auto ids = points_in(quad_points, region);
    require(!ids.empty(), what + " region " + region.describe() + " contains no material of the mode file");
    Penalty pen;
    Points X(long(ids.size()), 3);
    pen.stiffness.resize(long(ids.size()));
    for (size_t i = 0; i < ids.size(); ++i) {
      X.row(long(i)) = quad_points.row(ids[i]);
      const double lame = quad_lame(ids[i], 0) + 2 * quad_lame(ids[i], 1);
      pen.stiffness(long(i)) = options.solver.penalty_factor * lame * quad_volumes(ids[i]) / (quad_spacing * quad_spacing);
    }
    pen.points = skin_points(X, basis.evaluate(X, m, false), false);
    pen.S = pen.points.a * pen.stiffness.asDiagonal() * pen.points.a.transpose();
    return pen;
  }
};

Simulator::Simulator(const modes::ModeSet& ms, const SimulatorOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.options = options;
  s.basis = ms.basis;
  s.quad_points = ms.quadrature.points;
  s.stored_pressure = ms.pressure;
  s.stored_pressure_modes = ms.weights.cols();
  s.quad_volumes = ms.quadrature.volumes;
  s.quad_density = ms.materials.density;
  s.quad_lame = ms.materials.lame;
  s.length = ms.bounding_length > 0 ? ms.bounding_length : 1.0;
  s.quad_spacing = ms.settings.quad_spacing > 0 ? ms.settings.quad_spacing : s.length / 80;
  const long file_modes = ms.basis.modes();
  require(options.use_modes == -1 || (options.use_modes >= 1 && options.use_modes <= file_modes),
          "use_modes must be between 1 and the " + std::to_string(file_modes) + " modes of the mode file");
  require(options.time_step > 0 && std::isfinite(options.time_step), "time_step must be positive");
  require(options.gravity.allFinite() && options.initial_velocity.allFinite(), "gravity and initial velocity must be finite");
  s.m = options.use_modes < 0 ? file_modes : options.use_modes;
  s.n = s.m + ms.basis.driven_handles();
  s.N4 = 4 * s.n;
  s.driven_handle_claimed.assign(size_t(ms.basis.driven_handles()), 0);
  s.inertia = !options.is_static;

  // cubature for the elastic energy
  const std::string& method = options.cubature;
  require(method == "auto" || method == "fitted" || method == "grid" || method == "full",
          "cubature must be auto, fitted, grid or full (got '" + method + "')");
  require(options.cubature_points >= 0, "cubature_points must be >= 0");
  // a size covering the quadrature is the quadrature; static solves default to it (accuracy runs)
  std::string chosen = method != "auto" ? method : options.is_static ? (options.cubature_points > 0 ? "grid" : "full") : "fitted";
  if (options.cubature_points >= s.quad_points.rows()) chosen = "full";
  const std::vector<NeoHookean> quad_material = quadrature_materials(ms);
  CubatureFitSettings fs = options.cubature_fit;
  if (options.cubature_points > 0) fs.max_points = options.cubature_points;
  const double grid_spacing = ms.quadrature.spacing > 0 ? ms.quadrature.spacing : s.quad_spacing;
  CubatureFitSettings stored_settings;
  stored_settings.tolerance = ms.cubature.tolerance;
  const bool stored_rule_fits = !ms.cubature.empty() && ms.cubature.modes == s.m && fs == stored_settings;
  if (chosen == "fitted" && stored_rule_fits) {
    // the rule ffbuild fitted for exactly these modes and settings
    s.cubature = stored_fitted_rule(ms, s.quad_points);
    s.cubature_report.points = s.cubature.size();
    s.cubature_report.training_residual = ms.cubature.training_residual;
    s.cubature_report.validation_residual = ms.cubature.validation_residual;
    s.cubature_report.from_mode_file = true;
    logger()->info("fitted cubature from the mode file: {} points, force residual {:.2e} (validation {:.2e})",
                   s.cubature.size(), ms.cubature.training_residual, ms.cubature.validation_residual);
  } else if (chosen == "fitted") {
    s.cubature = fit_cubature(s.quad_points, s.quad_volumes, s.quad_density, quad_material, s.basis, s.m, s.length, fs,
                              &s.cubature_report);
    if (s.cubature_report.full_quadrature)
      logger()->info("cubature: a fitted rule would keep over a quarter of the {} quadrature points; the quadrature is used",
                     s.cubature.size());
    else
      logger()->info("fitted cubature: {} points from {} candidates, {} training poses, force residual {:.2e} "
                     "(validation {:.2e}), {:.2f} s",
                     s.cubature_report.points, s.cubature_report.candidates, s.cubature_report.poses,
                     s.cubature_report.training_residual, s.cubature_report.validation_residual, s.cubature_report.seconds);
  } else {
    const long wanted = chosen == "full" ? s.quad_points.rows() : options.cubature_points;
    s.cubature = select_cubature(s.quad_points, s.quad_volumes, grid_spacing, wanted);
  }
  // the stored rule and a fresh fit alike: a poor rule is said, not hidden. One that misses over a
  // fifth of the forces is broken (a stagnated fit: 0.87 moved a cloud's handles 20x too far;
  // the worst kept rule of the input table, 0.06, is only warned about), and the automatic choice
  // takes the quadrature itself instead (exact, slower); "fitted" keeps it as asked
  if (chosen == "fitted") {
    std::string note = cubature_fit_warning(s.cubature_report, fs.tolerance);
    const double broken = 0.2;
    if (!note.empty() && method == "auto" && s.cubature_report.validation_residual > broken) {
      s.cubature = select_cubature(s.quad_points, s.quad_volumes, grid_spacing, s.quad_points.rows());
      s.cubature_report.points = s.cubature.size();
      s.cubature_report.full_quadrature = true;
      note += "; cubature auto uses the full quadrature instead (" + std::to_string(s.cubature.size()) + " points)";
    }
    if (!note.empty()) {
      s.notes.push_back(note);
      logger()->warn("{}", note);
    }
  }
  s.elastic = s.make_elastic_term(s.cubature, quad_material);
  // a static solve on the full quadrature starts from the stored rule's answer when the file has
  // a sound rule for these modes (docs/simulation.md, "Static solves")
  CubatureFitReport stored_report;
  stored_report.points = long(ms.cubature.source.size());
  stored_report.training_residual = ms.cubature.training_residual;
  stored_report.validation_residual = ms.cubature.validation_residual;
  if (options.is_static && method == "auto" && chosen == "full" && stored_rule_fits &&
      cubature_fit_warning(stored_report, ms.cubature.tolerance).empty())
    s.fitted_start = s.make_elastic_term(stored_fitted_rule(ms, s.quad_points), quad_material);

  // reduced mass and gravity moment over the full quadrature, in chunks (memory stays small)
  s.mass.setZero(s.N4, s.N4);
  s.gravity_moment.setZero(s.N4);
  const long chunk = 4096;
  for (long start = 0; start < s.quad_points.rows(); start += chunk) {
    const long len = std::min(chunk, s.quad_points.rows() - start);
    const Points X = s.quad_points.middleRows(start, len);
    const modes::HandleWeights hw = s.basis.evaluate(X, s.m, false);
    const Eigen::RowVectorXd bound = hw.W.cwiseAbs().colwise().maxCoeff();
    s.weight_bound = start == 0 ? bound : s.weight_bound.cwiseMax(bound);
    const SkinnedPoints sp = skin_points(X, hw, false);
    const VectorX rv = s.quad_density.segment(start, len).cwiseProduct(s.quad_volumes.segment(start, len));
    s.mass.noalias() += sp.a * rv.asDiagonal() * sp.a.transpose();
    s.gravity_moment.noalias() += sp.a * rv;
  }
  s.pull_term.setZero(3, s.N4);
  s.point_force_term.setZero(3, s.N4);
  s.Z.setZero(3, s.N4);
  s.V.setZero(3, s.N4);
  s.Z_tilde = s.Z;
  if (!options.initial_velocity.isZero()) {
    // the handle velocity whose skinned velocity field best matches v0 (mass-weighted)
    const Eigen::LDLT<MatrixX> ldlt(s.mass);
    const VectorX c = ldlt.solve(s.gravity_moment);
    s.V = options.initial_velocity * c.transpose();
  }
}

Simulator::~Simulator() = default;
Simulator::Simulator(Simulator&&) noexcept = default;

bool Simulator::add_held(const geometry::Region& region) {
  Impl& s = *impl_;
  const double tol = 1e-9 * s.length;
  for (const auto& h : s.basis.regions.held)
    if (same_region(h, region, tol)) return true;
  Penalty pen = s.make_penalty(region, "held");
  s.penalties.push_back(std::move(pen));
  const std::string note = "held region " + region.describe() + " is not built into the mode file: held by penalties on " +
                           std::to_string(s.penalties.back().points.size()) + " points (factor " + std::to_string(s.options.solver.penalty_factor) + ")";
  s.notes.push_back(note);
  logger()->warn("{}", note);
  s.have_factor = false;
  return false;
}

std::pair<int, bool> Simulator::add_driven(const geometry::Region& region, const RigidMotion& motion) {
  Impl& s = *impl_;
  const double tol = 1e-9 * s.length;
  for (size_t r = 0; r < s.basis.regions.driven.size(); ++r)
    if (same_region(s.basis.regions.driven[r], region, tol)) {
      require(!s.driven_handle_claimed[r], "driven region " + region.describe() + " is driven twice");
      s.driven_handle_claimed[r] = 1;
      Driven d;
      d.handle = s.m + long(r);
      d.motion = motion;
      s.driven.push_back(d);
      return {int(s.driven.size()) - 1, true};
    }
  // penalty fallback: an id past the exact ones
  const size_t before = s.penalties.size();
  Penalty pen = s.make_penalty(region, "driven");
  pen.motion = motion;
  s.penalties.push_back(std::move(pen));
  const std::string note = "driven region " + region.describe() + " is not built into the mode file: driven by penalties on " +
                           std::to_string(s.penalties.back().points.size()) + " points";
  s.notes.push_back(note);
  logger()->warn("{}", note);
  s.have_factor = false;
  return {int(1000 + before), false};
}

void Simulator::set_driven_target(int id, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Impl& s = *impl_;
  if (id >= 1000) {
    require(size_t(id - 1000) < s.penalties.size(), "unknown driven id " + std::to_string(id));
    auto& p = s.penalties[size_t(id - 1000)];
    p.explicit_target = true;
    p.R = R;
    p.t = t;
    return;
  }
  require(id >= 0 && size_t(id) < s.driven.size(), "unknown driven id " + std::to_string(id));
  s.driven[size_t(id)].explicit_target = true;
  s.driven[size_t(id)].R = R;
  s.driven[size_t(id)].t = t;
}

void Simulator::add_pull(const Points& points, const Eigen::Vector3d& force) {
  Impl& s = *impl_;
  require(points.rows() > 0, "a pull needs at least one point");
  const SkinnedPoints sp = skin_points(points, s.basis.evaluate(points, s.m, false), false);
  s.pull_term += (force / double(points.rows())) * sp.a.rowwise().sum().transpose();
}

void Simulator::add_pull(const geometry::Region& region, const Eigen::Vector3d& force) {
  Impl& s = *impl_;
  const auto ids = points_in(s.quad_points, region);
  require(!ids.empty(), "pull region " + region.describe() + " contains no material of the mode file");
  // a body force over the region's material, in proportion to volume (as the FEM reference does)
  Points X(long(ids.size()), 3);
  VectorX share(long(ids.size()));
  for (size_t i = 0; i < ids.size(); ++i) {
    X.row(long(i)) = s.quad_points.row(ids[i]);
    share(long(i)) = s.quad_volumes(ids[i]);
  }
  share /= share.sum();
  const SkinnedPoints sp = skin_points(X, s.basis.evaluate(X, s.m, false), false);
  s.pull_term += force * (sp.a * share).transpose();
}

void Simulator::set_ground(const Eigen::Vector3d& normal, double offset, const Points& samples, double stiffness) {
  Impl& s = *impl_;
  require(normal.norm() > 0, "the ground normal must be nonzero");
  s.ground.active = true;
  s.ground.normal = normal.normalized();
  s.ground.offset = offset / normal.norm();
  s.ground.samples = skin_points(samples, s.basis.evaluate(samples, s.m, false), false);
  if (stiffness <= 0) {
    // a stiff spring per sample: (lambda + 2 mu) times the object's size, shared among the samples
    const double lame = (s.quad_lame.col(0) + 2 * s.quad_lame.col(1)).mean();
    stiffness = 1e2 * lame * s.length / std::max<double>(1.0, std::sqrt(double(samples.rows())));
  }
  s.ground.stiffness = stiffness;
  s.have_factor = false;
}

void Simulator::set_point_forces(const SkinnedPoints& points, const Points& forces) {
  Impl& s = *impl_;
  s.point_force_term.setZero(3, s.N4);
  if (forces.rows() == 0) return;  // removed
  require(forces.rows() == points.size() && forces.cols() == 3,
          "set_point_forces: one force (3 components) per skinned point (got " + std::to_string(forces.rows()) + " for " +
              std::to_string(points.size()) + " points)");
  require(points.a.rows() == s.N4,
          "set_point_forces: the points were skinned for another handle count (use this simulator's skin())");
  require(forces.allFinite(), "set_point_forces: the forces must be finite");
  s.point_force_term.noalias() = forces.transpose() * points.a.transpose();
}

void Simulator::add_energy_term(EnergyTerm term) {
  require(static_cast<bool>(term), "add_energy_term: empty function");
  impl_->engine_terms.push_back(std::move(term));
  impl_->have_factor = false;
}

StepReport Simulator::step() {
  Impl& s = *impl_;
  require(s.inertia, "step() is for dynamic simulators; use solve_static()");
  const HandleMatrix Z0 = s.Z;
  s.Z_tilde = s.Z + s.options.time_step * s.V;
  s.time += s.options.time_step;
  // warm start: the inertial prediction plus the last step's change of velocity (constant
  // acceleration), which saves about one Newton iteration per step on smooth motion
  s.Z = s.Z_tilde;
  if (s.V_previous.cols() == s.V.cols()) s.Z += s.options.time_step * (s.V - s.V_previous);
  StepReport r = s.newton();
  s.V_previous = s.V;
  s.V = (s.Z - Z0) / s.options.time_step;
  r.kinetic_energy = s.kinetic();
  return r;
}

namespace {
// The first pass's Newton tolerance (times L). The fitted rule's answer is about 1e-3 L from the
// full quadrature's anyway; on the beam at m = 32, 1e-4 L took 8.6 Newton iterations per load
// step in all against 10.3 at 1e-6 L, for the same final answer (probes within 1.5e-10 m);
// 1e-3 L took 8.1 but left the final answer 1.7e-8 m off, three times the static tolerance.
constexpr double kStaticStartTolerance = 1e-4;
}  // namespace

StepReport Simulator::solve_static(double fraction) {
  Impl& s = *impl_;
  require(!s.inertia, "solve_static() is for static simulators (SimulatorOptions::is_static)");
  s.load = fraction;
  s.time = fraction;
  if (s.fitted_start.empty()) {
    s.have_factor = false;
    return s.newton();
  }
  // Two passes (docs/simulation.md, "Static solves with a stored rule"): Newton on the fitted
  // rule, whose iterations cost a fraction of the full quadrature's, to kStaticStartTolerance;
  // then the full quadrature's objective from there, with the fitted rule's Hessian factored
  // once as the model (corrected by L-BFGS pairs) and the full Hessian only if that contracts
  // slowly. The factorisation is kept from the last load step for the first pass.
  const HandleMatrix Z0 = s.Z;
  const bool have_correction = s.static_correction.cols() == s.N4 && s.static_correction_load > 0;
  s.objective_term = &s.fitted_start;
  s.clear_pairs();
  // from the fitted rule's own answer at the last load step (the full quadrature's less the correction)
  if (have_correction) s.Z -= s.static_correction;
  const StepReport start = s.newton(kStaticStartTolerance, true);
  s.objective_term = nullptr;
  const HandleMatrix Z_fitted = s.Z;
  if (start.converged) {
    s.hessian_term = &s.fitted_start;
    // the full quadrature's answer differed from the fitted rule's by `static_correction` at the
    // last load step; that difference grows about in proportion to the load (one Newton
    // iteration fewer per load step on the beam)
    if (have_correction) s.Z += (fraction / s.static_correction_load) * s.static_correction;
  } else {
    s.Z = Z0;  // a failed start is dropped: the full quadrature's Newton from where this step began
  }
  s.have_factor = false;
  s.clear_pairs();
  StepReport r = s.newton(0, start.converged);
  s.hessian_term = nullptr;
  s.clear_pairs();
  if (start.converged && r.converged) {
    s.static_correction = s.Z - Z_fitted;
    s.static_correction_load = fraction;
  }
  r.iterations += start.iterations;
  r.factorizations += start.factorizations;
  r.watchdog_steps += start.watchdog_steps;
  r.watchdog_accepted += start.watchdog_accepted;
  return r;
}

double Simulator::time() const { return impl_->time; }
long Simulator::handles() const { return impl_->n; }
long Simulator::modes_used() const { return impl_->m; }
const HandleMatrix& Simulator::state() const { return impl_->Z; }
void Simulator::set_state(const HandleMatrix& Z, const HandleMatrix& velocity) {
  require(Z.cols() == impl_->N4 && velocity.cols() == impl_->N4, "state has the wrong number of handles");
  impl_->Z = Z;
  impl_->V = velocity;
  impl_->V_previous.resize(3, 0);  // no acceleration to extrapolate from a state set by hand
  impl_->static_correction.resize(3, 0);
  impl_->have_factor = false;
}
SkinnedPoints Simulator::skin(const Points& rest, bool with_gradients) const {
  std::vector<char> uncovered;
  modes::HandleWeights w = impl_->basis.evaluate(rest, impl_->m, with_gradients, &uncovered);
  // Output points beyond the kernels' reach (splat floaters, outliers the volume left out) and
  // points where the weights extrapolate beyond anything the body has (a thin feature the
  // quadrature grid missed: |W_j| above 1.5 x its largest over the quadrature points) take
  // the weights of their nearest quadrature point: the affine handles then carry them rigidly
  // with that point's neighbourhood instead of amplifying an unconstrained extrapolation.
  std::vector<long> far;
  const Eigen::RowVectorXd limit = 1.5 * impl_->weight_bound.head(w.W.cols()).array() + 1e-12;
  for (long p = 0; p < rest.rows(); ++p)
    if (uncovered[size_t(p)] || (w.W.row(p).cwiseAbs().array() > limit.array()).any()) far.push_back(p);
  if (!far.empty()) {
    using Tree = nanoflann::KDTreeEigenMatrixAdaptor<Points, 3, nanoflann::metric_L2_Simple>;
    const Tree tree(3, std::cref(impl_->quad_points), 16);
    Points anchors(long(far.size()), 3);
    for (size_t k = 0; k < far.size(); ++k) {
      Eigen::Index nearest = 0;
      double d2 = 0;
      tree.index->knnSearch(rest.row(far[k]).data(), 1, &nearest, &d2);
      anchors.row(long(k)) = impl_->quad_points.row(nearest);
    }
    const modes::HandleWeights wa = impl_->basis.evaluate(anchors, impl_->m, with_gradients);
    for (size_t k = 0; k < far.size(); ++k) {
      w.W.row(far[k]) = wa.W.row(long(k));
      if (with_gradients) w.gradient.row(far[k]) = wa.gradient.row(long(k));
    }
    logger()->warn("{} of {} output points lie beyond the kernels' reach or where the weights extrapolate; they "
                   "follow their nearest quadrature point (a finer --quad-spacing resolves thin features)",
                   far.size(), rest.rows());
  }
  return skin_points(rest, w, with_gradients);
}
const Cubature& Simulator::cubature() const { return impl_->cubature; }
long Simulator::static_start_points() const { return impl_->fitted_start.rule().size(); }
const CubatureFitReport& Simulator::cubature_report() const { return impl_->cubature_report; }
double Simulator::elastic_energy() const { return impl_->elastic_only(impl_->Z); }
double Simulator::kinetic_energy() const { return impl_->kinetic(); }
const MatrixX& Simulator::reduced_mass() const { return impl_->mass; }
double Simulator::objective(const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian, bool project) {
  if (gradient) gradient->resize(3, impl_->N4);
  return impl_->evaluate(Z, gradient, hessian, project);
}
std::vector<std::string> Simulator::notes() const { return impl_->notes; }

}  // namespace freeform::sim
