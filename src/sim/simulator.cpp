// The simulator (sim/simulator.hpp): the objective's terms composed once at set-up, the
// boundary conditions that choose which terms exist (held, driven, pulled, ground, the engine's),
// and time and load stepping through the Newton solver. It is one unit: every public call
// edits the same composition (Impl); the terms, the solver and the cubature choice are their
// own units (sim/terms/, newton_solver, cubature_choice).
#include "freeform/sim/simulator.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/modes/pressure_space.hpp"
#include "freeform/sim/cubature_choice.hpp"
#include "freeform/sim/newton_solver.hpp"
#include "freeform/sim/terms/elastic_term.hpp"
#include "freeform/sim/terms/ground_contact_term.hpp"
#include "freeform/sim/terms/inertia_term.hpp"
#include "freeform/sim/terms/load_term.hpp"
#include "freeform/sim/terms/penalty_term.hpp"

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

struct Driven {
  long handle = 0;  // column block 4 * handle of Z
  RigidMotion motion;
  bool explicit_target = false;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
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
  // the objective's other terms (sim/terms/): E = elastic + inertia + loads + penalties + ground + the engine's
  InertiaTerm inertia_term;  // dynamics only
  LoadTerm loads;
  std::vector<PenaltyTerm> penalties;
  std::vector<Driven> driven;
  std::vector<char> driven_handle_claimed;
  GroundContactTerm ground;
  std::vector<ColliderContactTerm> colliders;
  std::vector<Eigen::Isometry3d> collider_targets;  // the pose each reaches at the end of the step
  double constant_weight = 0;  // W_0 where the first mode is constant over the contact samples (free bodies), else 0
  std::vector<Simulator::EnergyTerm> engine_terms;
  std::vector<std::string> notes;

  HandleMatrix Z, V, Z_tilde;
  HandleMatrix V_previous;  // the velocity a step before, for the warm start's acceleration
  HandleMatrix Z_start;     // the state at the start of the step being taken
  double time = 0;
  double load = 1;       // current load fraction (static) or 1
  bool inertia = true;

  NewtonSolver newton_solver;

  // ----- objective -----
  /// The objective at Zc: the elastic energy of `term` (default: the objective's own rule) plus
  /// inertia, loads, penalties and the ground.
  double evaluate(const HandleMatrix& Zc, HandleMatrix* grad, MatrixX* hess, bool project, double* elastic_out = nullptr,
                  const ElasticTerm* term = nullptr, bool friction_bound = false) const {
    const ElasticTerm& e = term ? *term : objective_term ? *objective_term : elastic;
    const double elastic_energy = e.evaluate(Zc, grad, hess, project);
    if (elastic_out) *elastic_out = elastic_energy;
    if (grad) last_elastic = {Zc, *grad, elastic_energy, &e};  // the other terms add to grad below
    double E = elastic_energy;
    if (inertia) E += inertia_term.evaluate(Zc, Z_tilde, grad, hess);
    E += loads.evaluate(Zc, load, grad);
    // penalty targets move with the time in dynamics, with the load fraction in static solves
    for (const PenaltyTerm& pen : penalties) E += pen.evaluate(Zc, inertia ? time : load, !inertia, grad, hess);
    if (ground.active()) E += ground.evaluate(Zc, grad, hess, friction_bound);
    for (const ColliderContactTerm& c : colliders) {
      if (std::isinf(E)) return E;
      E += c.evaluate(Zc, grad, hess, project, friction_bound);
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

  /// One load step's solve (two passes with a stored fitted rule; docs/simulation.md).
  StepReport solve_static_step(double fraction);

  /// Whether the straight path from `from` to `to` stays clear of every contact: the ground's
  /// signed gap positive at `to`, and no sample crossing a collider on the way (CCD), which
  /// a positive distance at `to` alone does not rule out.
  bool reachable(const HandleMatrix& from, const HandleMatrix& to) const {
    if (ground.active() && !(ground.lowest_gap(to) > 0)) return false;
    for (const ColliderContactTerm& c : colliders)
      if (c.max_step(from, to - from) < 1) return false;
    return true;
  }

  /// The state Zc moved rigidly by `motion` (object frame): x -> R x + t for every point, exact
  /// when the first mode's weight is constant (constant_weight): its handle takes (R - I, t) / W_0
  /// and every handle is turned by R.
  HandleMatrix carried_by(const HandleMatrix& Zc, const Eigen::Isometry3d& motion) const {
    HandleMatrix out = motion.linear() * Zc;
    out.block<3, 3>(0, 0) += (motion.linear() - Eigen::Matrix3d::Identity()) / constant_weight;
    out.col(3) += motion.translation() / constant_weight;
    return out;
  }

  /// One round of advance_colliders: every collider moved as far toward its target as keeps
  /// the gaps at Z above a tenth of themselves; true when all are there.
  bool move_colliders(int round, bool carry) {
    bool reached = true;
    for (size_t c = 0; c < colliders.size(); ++c) {
      ColliderContactTerm& term = colliders[c];
      const Eigen::Isometry3d from = term.pose(), to = collider_targets[c];
      if (from.matrix() == to.matrix()) continue;
      double fraction = term.max_pose_fraction(Z, to);
      // a collider that strikes the body: start from the body carried along by the collider's
      // motion, so Newton answers the whole push at once instead of increment by increment
      if (carry && round == 0 && fraction < 1 && constant_weight != 0 && driven.empty()) {
        const HandleMatrix carried = carried_by(Z, to * from.inverse());
        const bool ok = reachable(Z, carried);
        if (ok) {
          Z = carried;
          fraction = term.max_pose_fraction(Z, to);
        }
        logger()->debug("{} strikes the body: carried start {}, fraction {}", term.name(), ok ? "taken" : "blocked", fraction);
      }
      term.set_pose(fraction >= 1 ? to : interpolate_pose(from, to, fraction));
      // the exact distances decide: a chord of the collider's turn that came too close is halved
      for (int k = 0; k < 40 && !(term.lowest_gap(Z) > 0); ++k) {
        fraction /= 2;
        term.set_pose(interpolate_pose(from, to, fraction));
      }
      if (fraction < 1) reached = false;
    }
    return reached;
  }

  /// Moves every collider to its target in increments that keep the gaps at Z above a tenth of
  /// themselves, solving (`solve`) after each so the object answers; one solve when nothing
  /// is in the way. A collider still short of its target after kColliderRounds fails the report.
  /// A collider whose first increment falls short on a free body starts Newton from the body
  /// carried by its motion; increments alone take about (its move in the step) / (the barrier's
  /// resting gap) rounds, too many for an arm striking at 1 m/s.
  StepReport advance_colliders(const std::function<StepReport()>& solve) {
    StepReport total;
    for (int round = 0;; ++round) {
      const bool reached = move_colliders(round, true);
      const StepReport r = solve();
      add_round(total, r, round == 0);
      if (reached || !r.converged) {
        if (round > 0) logger()->debug("colliders reached their poses in {} increments, {} Newton iterations", round + 1, total.iterations);
        return total;
      }
      if (round == kColliderRounds) {
        total.converged = false;
        for (size_t c = 0; c < colliders.size(); ++c)
          if (colliders[c].pose().matrix() != collider_targets[c].matrix())
            total.message = colliders[c].name() + " could not reach its pose in " + std::to_string(kColliderRounds) + " increments: the object is pinned "
                            "against it (held, or caught between colliders); slow the collider or free the object";
        return total;
      }
    }
  }

  /// Newton on the objective from Z. `tolerance` (relative to L; 0: the solver settings'),
  /// `keep_factor`: keep the first factorisation while it contracts fast, as dynamics does.
  StepReport newton(double tolerance = 0, bool keep_factor = false) {
    apply_driven(Z);
    const NewtonObjective f = objective();
    const bool reuse = keep_factor || (inertia && options.solver.reuse_hessian);
    StepReport report = newton_solver.minimise(f, Z, newton_tolerance(tolerance), reuse);
    if (!inertia) report.elastic_energy = reported_elastic(Z);  // a time step's comes with end_step
    return report;
  }

  /// The objective as Newton sees it, at the current stage (objective_term, hessian_term).
  NewtonObjective objective() {
    NewtonObjective f;
    f.value = [this](const HandleMatrix& Zc, HandleMatrix* grad) { return evaluate(Zc, grad, nullptr, false); };
    f.hessian = [this](const HandleMatrix& Zc, eigen::BlockSparseMatrix& H, const HessianRequest& r) {
      evaluate(Zc, nullptr, &H.make_dense(3 * N4), r.project, nullptr, r.model ? hessian_term : nullptr, r.friction_bound);
    };
    // the largest move over the objective's cubature points
    f.largest_move = [this](const HandleMatrix& D) { return elastic.points().largest_move(D); };
    if (ground.active() || !colliders.empty())
      f.max_step = [this](const HandleMatrix& Zc, const HandleMatrix& D) {
        double alpha = ground.active() ? ground.max_step(Zc, D) : 1.0;
        for (const ColliderContactTerm& c : colliders) alpha = std::min(alpha, c.max_step(Zc, D));
        return alpha;
      };
    // not a collider's touch: an arm's strike needs the watchdog (docs/simulation.md, "Watchdog step")
    f.in_contact = ground.active() && ground.touching();
    f.friction = ground.active() && ground.rubbing();
    for (const ColliderContactTerm& c : colliders) f.friction = f.friction || c.rubbing();
    f.fixed = fixed_mask();
    return f;
  }

  /// The Newton tolerance (m) for `tolerance` relative to L (0: the solver settings').
  double newton_tolerance(double tolerance = 0) const {
    const double relative = tolerance > 0                  ? tolerance
                            : options.solver.tolerance > 0 ? options.solver.tolerance
                                                           : (inertia ? kDynamicTolerance : kStaticTolerance);
    return relative * length;
  }

  double kinetic() const { return inertia_term.mass().size() > 0 ? inertia_term.kinetic(V) : 0.0; }

  /// Over the full quadrature, in chunks (memory stays small): the reduced mass M_A = sum_q
  /// rho_q V_q a_q a_q^T (when `with_mass`), the gravity moment sum_q rho_q V_q a_q and each
  /// handle's largest |weight|.
  struct QuadratureSums {
    MatrixX mass;
    VectorX gravity_moment;
    Eigen::RowVectorXd weight_bound;
  };
  QuadratureSums quadrature_sums(bool with_mass) const {
    QuadratureSums out;
    if (with_mass) out.mass = MatrixX::Zero(N4, N4);
    out.gravity_moment = VectorX::Zero(N4);
    const long chunk = 4096;
    for (long start = 0; start < quad_points.rows(); start += chunk) {
      const long len = std::min(chunk, quad_points.rows() - start);
      const Points X = quad_points.middleRows(start, len);
      const modes::HandleWeights hw = basis.evaluate(X, m, false);
      const Eigen::RowVectorXd bound = hw.W.cwiseAbs().colwise().maxCoeff();
      out.weight_bound = start == 0 ? bound : out.weight_bound.cwiseMax(bound);
      const SkinnedPoints sp = skin_points(X, hw, false);
      const VectorX rv = quad_density.segment(start, len).cwiseProduct(quad_volumes.segment(start, len));
      if (with_mass) out.mass.noalias() += sp.a * rv.asDiagonal() * sp.a.transpose();
      out.gravity_moment.noalias() += sp.a * rv;
    }
    return out;
  }
  double mass_total() const { return quad_density.cwiseProduct(quad_volumes).sum(); }

  double elastic_only(const HandleMatrix& Zc) const {
    return (objective_term ? *objective_term : elastic).evaluate(Zc, nullptr, nullptr, false);
  }

  // the elastic part of the objective's last evaluation with a gradient: where, its gradient,
  // its energy and the term evaluated
  struct ElasticSample {
    HandleMatrix Z, gradient;
    double energy = 0;
    const ElasticTerm* term = nullptr;
  };
  mutable ElasticSample last_elastic;

  /// The elastic energy at Zc for a step's report. Newton's converged answer is its last
  /// evaluated state plus one correction that moves no point more than the tolerance, so the
  /// last evaluation's energy plus its gradient times that correction is the energy there to
  /// second order in the tolerance; an evaluation of its own cost a fifth of a time step at
  /// m = 32 (docs/benchmarks.md). Evaluated when Zc is farther from the last evaluation.
  double reported_elastic(const HandleMatrix& Zc) const {
    const ElasticTerm& e = objective_term ? *objective_term : elastic;
    const ElasticSample& last = last_elastic;
    if (last.term == &e && last.Z.cols() == Zc.cols()) {
      const HandleMatrix correction = Zc - last.Z;
      if (e.points().largest_move(correction) <= newton_tolerance()) return last.energy + last.gradient.cwiseProduct(correction).sum();
    }
    return elastic_only(Zc);
  }

  /// The pressure space of the locking-free volumetric term (pressure_space.hpp) when the
  /// options ask for it and the material has a volumetric part; empty: pointwise.
  modes::PressureSpace chosen_pressure_space(const Cubature& rule, const std::vector<NeoHookean>& material) const {
    const VolumetricMode mode = options.solver.volumetric;
    if (mode == VolumetricMode::Pointwise) return {};
    // "auto" projects with the full quadrature and with a fitted cubature (which integrates the
    // full quadrature's forces), not with a coarsened grid: that one already under-integrates the
    // energy, and with the projection on top the beam came out too soft at m >= 32
    // (docs/locking.md has the measurements)
    if (mode == VolumetricMode::Auto && !rule.fitted && rule.coarsening > 1) return {};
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
  PenaltyTerm make_penalty(const geometry::Region& region, const std::string& what) const {
    const auto ids = points_in(quad_points, region);
    require(!ids.empty(), what + " region " + region.describe() + " contains no material of the mode file");
    Points X(long(ids.size()), 3);
    VectorX stiffness(long(ids.size()));
    for (size_t i = 0; i < ids.size(); ++i) {
      X.row(long(i)) = quad_points.row(ids[i]);
      const double lame = quad_lame(ids[i], 0) + 2 * quad_lame(ids[i], 1);
      stiffness(long(i)) = options.solver.penalty_factor * lame * quad_volumes(ids[i]) / (quad_spacing * quad_spacing);
    }
    return PenaltyTerm(skin_points(X, basis.evaluate(X, m, false), false), std::move(stiffness));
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

  // cubature for the elastic energy (cubature_choice.hpp)
  const std::vector<NeoHookean> quad_material = quadrature_materials(ms);
  CubatureRequest request;
  request.method = options.cubature;
  request.points = options.cubature_points;
  request.fit = options.cubature_fit;
  request.is_static = options.is_static;
  CubatureChoice choice = choose_cubature(ms, s.m, quad_material, request);
  s.cubature = std::move(choice.rule);
  s.cubature_report = choice.report;
  for (std::string& note : choice.notes) s.notes.push_back(std::move(note));
  s.elastic = s.make_elastic_term(s.cubature, quad_material);
  if (choice.static_start.size() > 0) s.fitted_start = s.make_elastic_term(choice.static_start, quad_material);

  // static solves need no mass (reduced_mass() makes it when asked): at the error estimate's
  // 4m modes it is 16x the reduced space's product
  Impl::QuadratureSums sums = s.quadrature_sums(s.inertia || !options.initial_velocity.isZero());
  MatrixX& mass = sums.mass;
  VectorX& gravity_moment = sums.gravity_moment;
  s.weight_bound = sums.weight_bound;
  s.Z.setZero(3, s.N4);
  s.V.setZero(3, s.N4);
  s.Z_tilde = s.Z;
  if (!options.initial_velocity.isZero()) {
    // the handle velocity whose skinned velocity field best matches v0 (mass-weighted)
    const Eigen::LDLT<MatrixX> ldlt(mass);
    const VectorX c = ldlt.solve(gravity_moment);
    s.V = options.initial_velocity * c.transpose();
  }
  s.inertia_term = InertiaTerm(std::move(mass), options.time_step);
  s.loads = LoadTerm(options.gravity, std::move(gravity_moment));
  NewtonSettings newton;
  newton.max_iterations = options.solver.max_iterations;
  newton.quasi_newton_pairs = options.solver.quasi_newton_pairs;
  newton.watchdog = options.solver.watchdog;
  s.newton_solver = NewtonSolver(newton);
}

Simulator::~Simulator() = default;
Simulator::Simulator(Simulator&&) noexcept = default;

bool Simulator::add_held(const geometry::Region& region) {
  Impl& s = *impl_;
  const double tol = 1e-9 * s.length;
  for (const auto& h : s.basis.regions.held)
    if (same_region(h, region, tol)) return true;
  PenaltyTerm pen = s.make_penalty(region, "held");
  s.penalties.push_back(std::move(pen));
  const std::string note = "held region " + region.describe() + " is not built into the mode file: held by penalties on " +
                           std::to_string(s.penalties.back().size()) + " points (factor " + std::to_string(s.options.solver.penalty_factor) + ")";
  s.notes.push_back(note);
  logger()->warn("{}", note);
  s.newton_solver.forget_factor();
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
  PenaltyTerm pen = s.make_penalty(region, "driven");
  pen.set_motion(motion);
  s.penalties.push_back(std::move(pen));
  const std::string note = "driven region " + region.describe() + " is not built into the mode file: driven by penalties on " +
                           std::to_string(s.penalties.back().size()) + " points";
  s.notes.push_back(note);
  logger()->warn("{}", note);
  s.newton_solver.forget_factor();
  return {int(1000 + before), false};
}

void Simulator::set_driven_target(int id, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Impl& s = *impl_;
  if (id >= 1000) {
    require(size_t(id - 1000) < s.penalties.size(), "unknown driven id " + std::to_string(id));
    s.penalties[size_t(id - 1000)].set_target(R, t);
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
  s.loads.add_pull(sp, VectorX::Constant(points.rows(), 1.0 / double(points.rows())), force);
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
  s.loads.add_pull(sp, share, force);
}

namespace {
/// The automatic contact settings, in the object's own scale: a barrier that starts a thousandth
/// of its size away; a stiffness at which a tenth of the samples carry the object's weight (under
/// the scene's gravity, at least 9.81 m/s^2) at half that distance, where -b' = (ln 2 + 1/2) dhat,
/// so a resting object settles inside the band, neither at its edge (where the barrier is soft)
/// nor pressed to the surface; and slip slower than 1e-5 L/s counted as sticking.
template <class Contact>
void fill_automatic_contact(Contact& contact, double length, double mass, double gravity) {
  if (contact.distance <= 0) contact.distance = 1e-3 * length;
  if (contact.stiffness <= 0)
    contact.stiffness = mass * std::max(gravity, 9.81) / (0.1 * (std::log(2.0) + 0.5) * contact.distance);
  if (contact.slip_velocity <= 0) contact.slip_velocity = 1e-5 * length;
}
}  // namespace

void Simulator::set_ground(const Eigen::Vector3d& normal, double offset, const Points& samples, double stiffness) {
  GroundContact contact;
  contact.normal = normal;
  contact.offset = offset;
  contact.stiffness = stiffness;
  set_ground(contact, samples);
}

void Simulator::set_ground(GroundContact contact, const Points& samples) {
  Impl& s = *impl_;
  fill_automatic_contact(contact, s.length, s.mass_total(), s.options.gravity.norm());
  s.ground = GroundContactTerm(contact, skin_points(samples, s.basis.evaluate(samples, s.m, false), false), s.Z);
  s.newton_solver.forget_factor();
}

int Simulator::add_collider(const geometry::TriangleMesh& mesh, ColliderContact contact, const Points& samples,
                            const Eigen::Isometry3d& pose, const std::string& name) {
  Impl& s = *impl_;
  fill_automatic_contact(contact, s.length, s.mass_total(), s.options.gravity.norm());
  SkinnedPoints skinned = skin_points(samples, s.basis.evaluate(samples, s.m, false), false);
  // a free body (its first mode constant) can be carried by a collider that strikes it
  const double w0 = skinned.a(3, 0);
  s.constant_weight = (skinned.a.row(3).array() - w0).abs().maxCoeff() < 1e-9 * std::abs(w0) ? w0 : 0;
  s.colliders.emplace_back(mesh, contact, std::move(skinned), s.Z, pose, name);
  s.collider_targets.push_back(pose);
  s.newton_solver.forget_factor();
  return int(s.colliders.size()) - 1;
}

void Simulator::set_collider_pose(int id, const Eigen::Isometry3d& pose) {
  require(id >= 0 && id < int(impl_->colliders.size()), "set_collider_pose: no collider " + std::to_string(id));
  require(pose.matrix().allFinite(), "set_collider_pose: the pose must be finite");
  impl_->collider_targets[size_t(id)] = pose;
}

const Eigen::Isometry3d& Simulator::collider_pose(int id) const {
  require(id >= 0 && id < int(impl_->colliders.size()), "collider_pose: no collider " + std::to_string(id));
  return impl_->colliders[size_t(id)].pose();
}

Eigen::Vector3d Simulator::collider_force(int id) const {
  require(id >= 0 && id < int(impl_->colliders.size()), "collider_force: no collider " + std::to_string(id));
  return impl_->colliders[size_t(id)].force(impl_->Z);
}

double Simulator::collider_gap(int id) const {
  require(id >= 0 && id < int(impl_->colliders.size()), "collider_gap: no collider " + std::to_string(id));
  return impl_->colliders[size_t(id)].lowest_gap(impl_->Z);
}

long Simulator::colliders() const { return long(impl_->colliders.size()); }

Eigen::Vector3d Simulator::ground_force() const {
  return impl_->ground.active() ? impl_->ground.force(impl_->Z) : Eigen::Vector3d::Zero();
}

double Simulator::ground_gap() const {
  return impl_->ground.active() ? impl_->ground.lowest_gap(impl_->Z) : std::numeric_limits<double>::infinity();
}

void Simulator::set_point_forces(const SkinnedPoints& points, const Points& forces) {
  Impl& s = *impl_;
  if (forces.rows() == 0) {  // removed
    s.loads.set_point_forces(points, forces);
    return;
  }
  require(forces.rows() == points.size() && forces.cols() == 3,
          "set_point_forces: one force (3 components) per skinned point (got " + std::to_string(forces.rows()) + " for " +
              std::to_string(points.size()) + " points)");
  require(points.a.rows() == s.N4,
          "set_point_forces: the points were skinned for another handle count (use this simulator's skin())");
  require(forces.allFinite(), "set_point_forces: the forces must be finite");
  s.loads.set_point_forces(points, forces);
}

void Simulator::add_energy_term(EnergyTerm term) {
  require(static_cast<bool>(term), "add_energy_term: empty function");
  impl_->engine_terms.push_back(std::move(term));
  impl_->newton_solver.forget_factor();
}

StepReport Simulator::step() {
  Impl& s = *impl_;
  begin_step();
  return end_step(s.colliders.empty() ? s.newton() : s.advance_colliders([&s] { return s.newton(); }));
}

void Simulator::begin_step() {
  Impl& s = *impl_;
  require(s.inertia, "step() is for dynamic simulators; use solve_static()");
  const HandleMatrix& Z0 = s.Z_start = s.Z;
  s.Z_tilde = s.Z + s.options.time_step * s.V;
  s.time += s.options.time_step;
  if (s.ground.active()) s.ground.begin_step(Z0, s.options.time_step);  // lags friction's normal forces
  for (ColliderContactTerm& c : s.colliders) c.begin_step(Z0, s.options.time_step);
  // warm start: the inertial prediction plus the last step's change of velocity (constant
  // acceleration), which saves about one Newton iteration per step on smooth motion
  s.Z = s.Z_tilde;
  if (s.V_previous.cols() == s.V.cols()) s.Z += s.options.time_step * (s.V - s.V_previous);
  // a warm start the contact does not admit starts where the last step ended
  if (!s.reachable(Z0, s.Z)) s.Z = Z0;
}

bool Simulator::move_colliders(int round, bool carry) { return impl_->move_colliders(round, carry); }

NewtonObjective Simulator::step_objective() {
  impl_->apply_driven(impl_->Z);
  return impl_->objective();
}

double Simulator::step_tolerance() const { return impl_->newton_tolerance(); }
HandleMatrix& Simulator::step_state() { return impl_->Z; }

StepReport Simulator::end_step(StepReport report) {
  Impl& s = *impl_;
  s.V_previous = s.V;
  s.V = (s.Z - s.Z_start) / s.options.time_step;
  report.kinetic_energy = s.kinetic();
  report.elastic_energy = s.reported_elastic(s.Z);
  return report;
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
  for (ColliderContactTerm& c : s.colliders) c.begin_step(s.Z, 0);
  if (s.colliders.empty()) return s.solve_static_step(fraction);
  return s.advance_colliders([&s, fraction] { return s.solve_static_step(fraction); });
}

StepReport Simulator::Impl::solve_static_step(double fraction) {
  Impl& s = *this;
  if (s.fitted_start.empty()) {
    s.newton_solver.forget_factor();
    return s.newton(0, s.options.static_keeps_factor);
  }
  // Two passes (docs/simulation.md, "Static solves with a stored rule"): Newton on the fitted
  // rule, whose iterations cost a fraction of the full quadrature's, to kStaticStartTolerance;
  // then the full quadrature's objective from there, with the fitted rule's Hessian factored
  // once as the model (corrected by L-BFGS pairs) and the full Hessian only if that contracts
  // slowly. The factorisation is kept from the last load step for the first pass.
  const HandleMatrix Z0 = s.Z;
  const bool have_correction = s.static_correction.cols() == s.N4 && s.static_correction_load > 0;
  s.objective_term = &s.fitted_start;
  s.newton_solver.clear_pairs();
  // from the fitted rule's own answer at the last load step (the full quadrature's less the correction)
  if (have_correction) s.Z -= s.static_correction;
  if (!s.reachable(Z0, s.Z)) s.Z = Z0;  // not through the ground or a collider
  const StepReport start = s.newton(kStaticStartTolerance, true);
  s.objective_term = nullptr;
  const HandleMatrix Z_fitted = s.Z;
  if (start.converged) {
    s.hessian_term = &s.fitted_start;
    // the full quadrature's answer differed from the fitted rule's by `static_correction` at the
    // last load step; that difference grows about in proportion to the load (one Newton
    // iteration fewer per load step on the beam)
    if (have_correction) s.Z += (fraction / s.static_correction_load) * s.static_correction;
    if (!s.reachable(Z_fitted, s.Z)) s.Z = Z_fitted;
  } else {
    s.Z = Z0;  // a failed start is dropped: the full quadrature's Newton from where this step began
  }
  s.newton_solver.forget_factor();
  s.newton_solver.clear_pairs();
  StepReport r = s.newton(0, start.converged);
  s.hessian_term = nullptr;
  s.newton_solver.clear_pairs();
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
const HandleMatrix& Simulator::velocity() const { return impl_->V; }
void Simulator::set_state(const HandleMatrix& Z, const HandleMatrix& velocity) {
  require(Z.cols() == impl_->N4 && velocity.cols() == impl_->N4, "state has the wrong number of handles");
  impl_->Z = Z;
  impl_->V = velocity;
  impl_->V_previous.resize(3, 0);  // no acceleration to extrapolate from a state set by hand
  impl_->static_correction.resize(3, 0);
  impl_->newton_solver.forget_factor();
}
SkinnedPoints Simulator::skin(const Points& rest, bool with_gradients) const {
  return skin_points(rest, handle_weights(rest, with_gradients), with_gradients);
}

modes::HandleWeights Simulator::handle_weights(const Points& rest, bool with_gradients) const {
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
                   "follow their nearest quadrature point (a finer quadrature.spacing resolves thin features)",
                   far.size(), rest.rows());
  }
  return w;
}
const Cubature& Simulator::cubature() const { return impl_->cubature; }
long Simulator::static_start_points() const { return impl_->fitted_start.rule().size(); }
const CubatureFitReport& Simulator::cubature_report() const { return impl_->cubature_report; }
double Simulator::elastic_energy() const { return impl_->elastic_only(impl_->Z); }
double Simulator::kinetic_energy() const { return impl_->kinetic(); }
const MatrixX& Simulator::reduced_mass() const {
  Impl& s = *impl_;
  if (s.inertia_term.mass().size() == 0)  // static: made when asked
    s.inertia_term = InertiaTerm(s.quadrature_sums(true).mass, s.options.time_step);
  return s.inertia_term.mass();
}
double Simulator::objective(const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian, bool project) {
  if (gradient) gradient->resize(3, impl_->N4);
  return impl_->evaluate(Z, gradient, hessian, project);
}
std::vector<std::string> Simulator::notes() const { return impl_->notes; }
double Simulator::mass() const { return impl_->mass_total(); }
double Simulator::length() const { return impl_->length; }
const SimulatorOptions& Simulator::options() const { return impl_->options; }

}  // namespace freeform::sim
