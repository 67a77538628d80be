// Full-order FEM reference: quadratic tetrahedra, stable Neo-Hookean, Newton (fem/fem_solver.hpp).
// It is one unit: the element assembly, the Dirichlet elimination and Newton share the solver's
// degree-of-freedom numbering and its kept CHOLMOD analysis; the element itself is p2_element.
#include "freeform/fem/fem_solver.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/Dense>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/fem/p2_element.hpp"
#include "freeform/fem/tet_locator.hpp"
#include "freeform/sim/neo_hookean.hpp"

namespace freeform::fem {
namespace {

using Mat30 = Eigen::Matrix<double, 30, 30>;
using p2::Grad10;
using p2::kQuadPoints;
using p2::quad_barycentric;
using p2::reference_mass;
using p2::shape_gradients;
using p2::shape_values;

}  // namespace

struct FemSolver::Impl {
  QuadraticTetMesh mesh;
  FemOptions opt;
  long nodes = 0, elements = 0;
  double length = 1;
  // per quadrature point (element e, point q at index 4 e + q)
  std::vector<Grad10> grads;
  VectorX weight, lam, mu, rho;
  Points qpos;
  Eigen::Matrix<double, kQuadPoints, 10> N_at_q;
  Eigen::Matrix<double, 10, 10> mass_ref;
  VectorX elem_volume, elem_density;
  // boundary conditions
  std::vector<int> kind;  // 0 free, 1 held, 2 + k driven k
  struct Driven { geometry::Region region; geometry::RigidMotion motion; };
  std::vector<Driven> driven;
  std::vector<long> free_index;
  long n_free = 0;
  bool pattern_ready = false;
  // state
  Points x, v;  // N x 3
  Points f_gravity, f_pull;  // nodal forces at load fraction 1
  Points x_tilde;
  double time = 0, load = 0;
  // Hessian pattern: full symmetric matrix on free dofs, node blocks 3 x 3
  SparseMatrix K;
  std::vector<long> block_base;   // elements x 100: position of entry (3A, 3B) or -1
  std::vector<long> block_stride; // free node B -> 3 * (neighbours of B)
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> chol;
  bool analyzed = false;

  // point location in the rest mesh, built on first use and kept (probes are evaluated per frame)
  Tets corners;
  mutable std::unique_ptr<TetLocator> located;
  const TetLocator& locator() const {
    if (!located) located = std::make_unique<TetLocator>(mesh.nodes, corners);
    return *located;
  }

  sim::NeoHookean law(long p) const { return sim::NeoHookean{lam(p), mu(p)}; }

  Eigen::Matrix3d deformation_gradient(long e, int q, const Points& X) const {
    Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
    const Grad10& G = grads[size_t(kQuadPoints * e + q)];
    for (int a = 0; a < 10; ++a) F += X.row(mesh.elements(e, a)).transpose() * G.row(a);
    return F;
  }

  double elastic(const Points& X) const {
    return tbb::parallel_reduce(
        tbb::blocked_range<long>(0, elements, 512), 0.0,
        [&](const tbb::blocked_range<long>& r, double acc) {
          for (long e = r.begin(); e < r.end(); ++e)
            for (int q = 0; q < kQuadPoints; ++q) {
              const long p = kQuadPoints * e + q;
              acc += weight(p) * law(p).energy(deformation_gradient(e, q, X));
            }
          return acc;
        },
        std::plus<double>());
  }

  double inertia(const Points& X) const {
    if (opt.is_static) return 0;
    double s = 0;
    const Points d = X - x_tilde;
    for (long e = 0; e < elements; ++e) {
      Eigen::Matrix<double, 10, 3> de;
      for (int a = 0; a < 10; ++a) de.row(a) = d.row(mesh.elements(e, a));
      s += elem_density(e) * elem_volume(e) * (de.transpose() * mass_ref * de).trace();
    }
    return 0.5 * s / (opt.time_step * opt.time_step);
  }

  double external_work(const Points& X) const {
    return load_forces().cwiseProduct(X - mesh.nodes).sum();
  }
  Points load_forces() const { return (opt.is_static ? load : 1.0) * (f_gravity + f_pull); }

  double total(const Points& X) const { return elastic(X) + inertia(X) - external_work(X); }

  void build_pattern() {
    free_index.assign(size_t(nodes), -1);
    n_free = 0;
    for (long a = 0; a < nodes; ++a)
      if (kind[size_t(a)] == 0) free_index[size_t(a)] = n_free++;
    require(n_free > 0, "FEM reference: every node is held or driven; nothing to solve");
    std::vector<std::vector<long>> nbr(static_cast<size_t>(n_free));
    for (long e = 0; e < elements; ++e)
      for (int a = 0; a < 10; ++a) {
        const long A = free_index[size_t(mesh.elements(e, a))];
        if (A < 0) continue;
        for (int b = 0; b < 10; ++b) {
          const long B = free_index[size_t(mesh.elements(e, b))];
          if (B >= 0) nbr[size_t(B)].push_back(A);
        }
      }
    long nnz = 0;
    for (auto& n : nbr) {
      std::sort(n.begin(), n.end());
      n.erase(std::unique(n.begin(), n.end()), n.end());
      nnz += 9 * long(n.size());
    }
    const long dofs = 3 * n_free;
    K.resize(dofs, dofs);
    K.resizeNonZeros(nnz);
    block_stride.assign(size_t(n_free), 0);
    long pos = 0;
    std::vector<long> col_start(static_cast<size_t>(n_free));
    for (long B = 0; B < n_free; ++B) {
      const long c = long(nbr[size_t(B)].size());
      block_stride[size_t(B)] = 3 * c;
      col_start[size_t(B)] = pos;
      for (int t = 0; t < 3; ++t) {
        K.outerIndexPtr()[3 * B + t] = int(pos);
        for (long A : nbr[size_t(B)])
          for (int r = 0; r < 3; ++r) K.innerIndexPtr()[pos++] = int(3 * A + r);
      }
    }
    K.outerIndexPtr()[dofs] = int(pos);
    block_base.assign(size_t(elements) * 100, -1);
    tbb::parallel_for(tbb::blocked_range<long>(0, elements, 256), [&](const tbb::blocked_range<long>& r) {
      for (long e = r.begin(); e < r.end(); ++e)
        for (int b = 0; b < 10; ++b) {
          const long B = free_index[size_t(mesh.elements(e, b))];
          if (B < 0) continue;
          const auto& n = nbr[size_t(B)];
          for (int a = 0; a < 10; ++a) {
            const long A = free_index[size_t(mesh.elements(e, a))];
            if (A < 0) continue;
            const long k = long(std::lower_bound(n.begin(), n.end(), A) - n.begin());
            block_base[size_t(100 * e + 10 * a + b)] = col_start[size_t(B)] + 3 * k;
          }
        }
    });
    analyzed = false;
    pattern_ready = true;
  }

  /// Gradient on free dofs (3 n_free) and, if `hessian`, the Hessian values into K.
  VectorX assemble(const Points& X, bool hessian, bool project) {
    VectorX g = VectorX::Zero(3 * n_free);
    if (hessian) std::fill(K.valuePtr(), K.valuePtr() + K.nonZeros(), 0.0);
    const double inv_h2 = opt.is_static ? 0.0 : 1.0 / (opt.time_step * opt.time_step);
    const long block = 1024;
    std::vector<Mat30> Ke(static_cast<size_t>(block));
    std::vector<Eigen::Matrix<double, 10, 3>> ge(static_cast<size_t>(block));
    const Points d = opt.is_static ? Points() : Points(X - x_tilde);
    for (long e0 = 0; e0 < elements; e0 += block) {
      const long e1 = std::min(elements, e0 + block);
      tbb::parallel_for(tbb::blocked_range<long>(e0, e1, 64), [&](const tbb::blocked_range<long>& r) {
        for (long e = r.begin(); e < r.end(); ++e) {
          Mat30& H = Ke[size_t(e - e0)];
          Eigen::Matrix<double, 10, 3>& G = ge[size_t(e - e0)];
          G.setZero();
          if (hessian) H.setZero();
          for (int q = 0; q < kQuadPoints; ++q) {
            const long p = kQuadPoints * e + q;
            const Grad10& B = grads[size_t(p)];
            const Eigen::Matrix3d F = deformation_gradient(e, q, X);
            const sim::NeoHookean nh = law(p);
            G.noalias() += weight(p) * B * nh.stress(F).transpose();
            if (!hessian) continue;
            const sim::Mat9 h9 = project ? nh.projected_hessian(F) : nh.hessian(F);
            // dvec(F)/dx: vec index r + 3 s, dof 3 a + r -> B(a, s)
            Eigen::Matrix<double, 9, 30> D = Eigen::Matrix<double, 9, 30>::Zero();
            for (int a = 0; a < 10; ++a)
              for (int s = 0; s < 3; ++s)
                for (int rr = 0; rr < 3; ++rr) D(rr + 3 * s, 3 * a + rr) = B(a, s);
            H.noalias() += weight(p) * D.transpose() * h9 * D;
          }
          if (!opt.is_static) {
            Eigen::Matrix<double, 10, 3> de;
            for (int a = 0; a < 10; ++a) de.row(a) = d.row(mesh.elements(e, a));
            const double m = elem_density(e) * elem_volume(e) * inv_h2;
            G.noalias() += m * mass_ref * de;
            if (hessian)
              for (int a = 0; a < 10; ++a)
                for (int b = 0; b < 10; ++b)
                  for (int rr = 0; rr < 3; ++rr) H(3 * a + rr, 3 * b + rr) += m * mass_ref(a, b);
          }
        }
      });
      for (long e = e0; e < e1; ++e) {
        const Mat30& H = Ke[size_t(e - e0)];
        for (int a = 0; a < 10; ++a) {
          const long A = free_index[size_t(mesh.elements(e, a))];
          if (A < 0) continue;
          g.segment<3>(3 * A) += ge[size_t(e - e0)].row(a).transpose();
          if (!hessian) continue;
          for (int b = 0; b < 10; ++b) {
            const long base = block_base[size_t(100 * e + 10 * a + b)];
            if (base < 0) continue;
            const long stride = block_stride[size_t(free_index[size_t(mesh.elements(e, b))])];
            for (int t = 0; t < 3; ++t)
              for (int rr = 0; rr < 3; ++rr) K.valuePtr()[base + t * stride + rr] += H(3 * a + rr, 3 * b + t);
          }
        }
      }
    }
    const Points f = load_forces();
    for (long a = 0; a < nodes; ++a) {
      const long A = free_index[size_t(a)];
      if (A >= 0) g.segment<3>(3 * A) -= f.row(a).transpose();
    }
    return g;
  }

  bool factorize() {
    if (!analyzed) {
      chol.cholmod().print = 0;  // an indefinite Hessian is expected (and handled) far from equilibrium
      chol.analyzePattern(K);
      analyzed = true;
    }
    chol.factorize(K);
    return chol.info() == Eigen::Success;
  }

  void place_driven(double when) {
    for (long a = 0; a < nodes; ++a) {
      const int k = kind[size_t(a)];
      if (k < 2) continue;
      const auto [R, t] = driven[size_t(k - 2)].motion.at(when, opt.is_static);
      x.row(a) = (R * mesh.nodes.row(a).transpose() + t).transpose();
    }
  }

  /// The Newton step at `at` and the gradient there, both over the free dofs (`step`) and the
  /// step also as node rows (`dx`, zero on held and driven nodes); the PSD-projected Hessian when
  /// the exact one is indefinite. False (and `rep.message`) when even that cannot be factored.
  bool newton_step(const Points& at, VectorX& g, VectorX& step, Points& dx, bool& project, FemStepReport& rep, int it) {
    project = false;
    Stopwatch clock;
    g = assemble(at, true, false);
    const double t_assemble = clock.seconds();
    ++rep.factorizations;
    bool ok = factorize();
    logger()->debug("FEM Newton {}: assembly {:.3f} s, factorisation {:.3f} s ({} nonzeros in the Hessian)", it + 1,
                    t_assemble, clock.seconds() - t_assemble, K.nonZeros());
    if (ok) {
      step = -chol.solve(g);
      ok = chol.info() == Eigen::Success && step.allFinite() && step.dot(g) < 0;
    }
    if (!ok) {  // indefinite exact Hessian: Newton with the per-point PSD projection
      project = true;
      ++rep.projected;
      assemble(at, true, true);
      ++rep.factorizations;
      if (!factorize()) {
        rep.message = "the projected Hessian is singular (a free part of the mesh with no support?); hold or drive "
                      "some material, or use a dynamic scene";
        return false;
      }
      step = -chol.solve(g);
    }
    dx = Points::Zero(nodes, 3);
    for (long a = 0; a < nodes; ++a) {
      const long A = free_index[size_t(a)];
      if (A >= 0) dx.row(a) = step.segment<3>(3 * A).transpose();
    }
    return true;
  }

  /// Newton on the total energy from the current x (driven nodes already placed).
  FemStepReport newton() {
    FemStepReport rep;
    if (!pattern_ready) build_pattern();
    double E = total(x);
    for (int it = 0; it < opt.max_iterations; ++it) {
      ++rep.iterations;
      bool project = false;
      VectorX g, step;
      Points dx;
      if (!newton_step(x, g, step, dx, project, rep, it)) return rep;
      const double slope = step.dot(g);
      double alpha = 1, E_new = total(x + dx);
      // once the predicted decrease is below the round-off of the energy, the line search can
      // only see noise: take the full Newton step
      const bool at_roundoff = std::abs(slope) < 1e-13 * (std::abs(E) + 1.0);
      if (opt.watchdog && !at_roundoff && !(E_new <= E + 1e-4 * slope) && std::isfinite(E_new) &&
          it + 1 < opt.max_iterations) {
        // watchdog (Chamberlain et al. 1982; the reduced solver does the same, sim/simulator.cpp):
        // the full step raised the energy, as it does when a much stiffer part of the body turns
        // along its tangent and stretches; one Newton step from there, kept if it lands below
        // E + Armijo, takes the turn in two steps instead of a long backtracking creep
        const Points x_trial = x + dx;
        VectorX g_trial, step_trial;
        Points dx_trial;
        bool project_trial = false;
        FemStepReport extra;
        if (newton_step(x_trial, g_trial, step_trial, dx_trial, project_trial, extra, it)) {
          rep.factorizations += extra.factorizations;
          rep.projected += extra.projected;
          bool kept = false;
          for (double beta : {1.0, 0.5, 0.25}) {
            const double E_watch = total(x_trial + beta * dx_trial);
            if (E_watch <= E + 1e-4 * slope) {
              x = x_trial + beta * dx_trial;
              rep.last_move = (dx + beta * dx_trial).cwiseAbs().maxCoeff();
              logger()->debug("FEM Newton {}: watchdog step kept, energy {:.12g} -> {:.12g}", it + 1, E, E_watch);
              E = E_watch;
              ++rep.iterations;
              ++it;
              kept = true;
              break;
            }
          }
          if (kept) continue;
        }
      }
      while (!at_roundoff && !(E_new <= E + 1e-4 * alpha * slope) && alpha > 1e-10) {
        alpha *= 0.5;
        E_new = total(x + alpha * dx);
      }
      const double move = dx.cwiseAbs().maxCoeff();
      if (alpha <= 1e-10) {
        // no decrease at all: at round-off level the full step is as good as converged
        if (move < 1e3 * opt.tolerance * length) {
          rep.converged = true;
          rep.last_move = move;
          break;
        }
        std::ostringstream m;
        m << "the line search found no decrease at Newton iteration " << it + 1 << " (largest node move of the step "
          << move << " m); try more load steps or a smaller time step";
        rep.message = m.str();
        rep.energy = E;
        return rep;
      }
      x += alpha * dx;
      E = E_new;
      rep.last_move = alpha * move;
      logger()->debug("FEM Newton {}: step {:.3e} m, alpha {:.3g}, energy {:.12g}{}", it + 1, move, alpha, E,
                      project ? " (projected)" : "");
      if (alpha == 1 && move < opt.tolerance * length) {
        rep.converged = true;
        break;
      }
    }
    if (!rep.converged) {
      std::ostringstream m;
      m << "Newton did not converge in " << opt.max_iterations << " iterations (last node move " << rep.last_move
        << " m, tolerance " << opt.tolerance * length << " m); try more load steps, a smaller time step or a larger "
        << "max_iterations";
      rep.message = m.str();
    }
    rep.energy = E;
    rep.elastic_energy = elastic(x);
    return rep;
  }

  FemStepReport solve_to(double from, double to, int depth) {
    const Points saved = x;
    load = to;
    place_driven(to);
    FemStepReport r = newton();
    if (r.converged || depth >= opt.max_subdivisions) return r;
    x = saved;
    const double mid = 0.5 * (from + to);
    FemStepReport a = solve_to(from, mid, depth + 1);
    if (!a.converged) return a;
    FemStepReport b = solve_to(mid, to, depth + 1);
    b.iterations += a.iterations + r.iterations;
    b.factorizations += a.factorizations + r.factorizations;
    b.projected += a.projected + r.projected;
    b.substeps = a.substeps + b.substeps;
    return b;
  }
};

FemSolver::FemSolver(QuadraticTetMesh mesh, const material::Material& base,
                     const std::vector<material::MaterialOverride>& overrides, const FemOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  require(mesh.elements.rows() > 0, "FEM reference: the mesh has no elements");
  material::validate(base, "FEM material");
  require(options.tolerance > 0 && options.max_iterations > 0, "FEM reference: tolerance and max_iterations must be positive");
  require(options.is_static || options.time_step > 0, "FEM reference: the time step must be positive");
  s.mesh = std::move(mesh);
  s.opt = options;
  s.nodes = s.mesh.nodes.rows();
  s.elements = s.mesh.elements.rows();
  s.corners = s.mesh.elements.leftCols<4>();
  const Eigen::Vector3d lo = s.mesh.nodes.colwise().minCoeff(), hi = s.mesh.nodes.colwise().maxCoeff();
  s.length = (hi - lo).maxCoeff();
  const auto& qb = quad_barycentric();
  for (int q = 0; q < kQuadPoints; ++q) s.N_at_q.row(q) = shape_values(qb[size_t(q)]).transpose();
  s.mass_ref = reference_mass();
  const long P = kQuadPoints * s.elements;
  s.grads.resize(size_t(P));
  s.weight.resize(P);
  s.qpos.resize(P, 3);
  s.elem_volume.resize(s.elements);
  for (long e = 0; e < s.elements; ++e) {
    const Eigen::Vector3d a = s.mesh.nodes.row(s.mesh.elements(e, 0)).transpose();
    Eigen::Matrix3d D;
    for (int c = 0; c < 3; ++c) D.col(c) = s.mesh.nodes.row(s.mesh.elements(e, c + 1)).transpose() - a;
    const double vol = D.determinant() / 6.0;
    require(vol > 0, "FEM reference: element " + std::to_string(e) + " is degenerate or inverted in the rest mesh");
    s.elem_volume(e) = vol;
    const Eigen::Matrix3d Dinv = D.inverse();  // rows: gradients of l1, l2, l3
    Eigen::Matrix<double, 4, 3> gl;
    gl.bottomRows<3>() = Dinv;
    gl.row(0) = -Dinv.colwise().sum();
    for (int q = 0; q < kQuadPoints; ++q) {
      const long p = kQuadPoints * e + q;
      s.grads[size_t(p)] = shape_gradients(qb[size_t(q)], gl);
      s.weight(p) = vol / kQuadPoints;
      Eigen::Vector3d X = Eigen::Vector3d::Zero();
      for (int c = 0; c < 4; ++c) X += qb[size_t(q)](c) * s.mesh.nodes.row(s.mesh.elements(e, c)).transpose();
      s.qpos.row(p) = X.transpose();
    }
  }
  const material::PointMaterials pm = material::assign_materials(s.qpos, base, overrides);
  s.lam = pm.lame.col(0);
  s.mu = pm.lame.col(1);
  s.rho = pm.density;
  s.elem_density.resize(s.elements);
  for (long e = 0; e < s.elements; ++e) s.elem_density(e) = s.rho.segment<kQuadPoints>(kQuadPoints * e).mean();
  s.kind.assign(size_t(s.nodes), 0);
  s.x = s.mesh.nodes;
  s.v = Points::Zero(s.nodes, 3);
  s.v.rowwise() = options.initial_velocity.transpose();
  s.f_pull = Points::Zero(s.nodes, 3);
  s.f_gravity = Points::Zero(s.nodes, 3);
  for (long e = 0; e < s.elements; ++e)
    for (int q = 0; q < kQuadPoints; ++q) {
      const long p = kQuadPoints * e + q;
      for (int a = 0; a < 10; ++a)
        s.f_gravity.row(s.mesh.elements(e, a)) += (s.weight(p) * s.rho(p) * s.N_at_q(q, a)) * options.gravity.transpose();
    }
}

FemSolver::~FemSolver() = default;
FemSolver::FemSolver(FemSolver&&) noexcept = default;

long FemSolver::add_held(const geometry::Region& region) {
  Impl& s = *impl_;
  long n = 0;
  for (long a = 0; a < s.nodes; ++a)
    if (region.contains(s.mesh.nodes.row(a).transpose())) {
      s.kind[size_t(a)] = 1;
      s.v.row(a).setZero();
      ++n;
    }
  require(n > 0, "FEM reference: held region " + region.describe() + " contains no mesh node");
  s.pattern_ready = false;
  return n;
}

long FemSolver::add_driven(const geometry::Region& region, const geometry::RigidMotion& motion) {
  Impl& s = *impl_;
  s.driven.push_back({region, motion});
  long n = 0;
  for (long a = 0; a < s.nodes; ++a)
    if (region.contains(s.mesh.nodes.row(a).transpose())) {
      s.kind[size_t(a)] = int(1 + s.driven.size());
      ++n;
    }
  require(n > 0, "FEM reference: driven region " + region.describe() + " contains no mesh node");
  s.pattern_ready = false;
  return n;
}

void FemSolver::add_pull(const Points& points, const Eigen::Vector3d& force) {
  Impl& s = *impl_;
  require(points.rows() > 0, "a pull needs at least one point");
  for (long i = 0; i < points.rows(); ++i) {
    const TetLocation loc = s.locator().locate(points.row(i).transpose());
    const Eigen::Matrix<double, 10, 1> N = shape_values(loc.barycentric);
    for (int a = 0; a < 10; ++a)
      s.f_pull.row(s.mesh.elements(loc.tet, a)) += (N(a) / double(points.rows())) * force.transpose();
  }
}

void FemSolver::add_pull(const geometry::Region& region, const Eigen::Vector3d& force) {
  Impl& s = *impl_;
  double volume = 0;
  for (long p = 0; p < s.qpos.rows(); ++p)
    if (region.contains(s.qpos.row(p).transpose())) volume += s.weight(p);
  require(volume > 0, "FEM reference: pull region " + region.describe() + " contains no material");
  for (long e = 0; e < s.elements; ++e)
    for (int q = 0; q < kQuadPoints; ++q) {
      const long p = kQuadPoints * e + q;
      if (!region.contains(s.qpos.row(p).transpose())) continue;
      for (int a = 0; a < 10; ++a)
        s.f_pull.row(s.mesh.elements(e, a)) += (s.weight(p) / volume * s.N_at_q(q, a)) * force.transpose();
    }
}

FemStepReport FemSolver::solve_static(double fraction) {
  Impl& s = *impl_;
  require(s.opt.is_static, "solve_static on a dynamic FEM solver");
  FemStepReport r = s.solve_to(s.load, fraction, 0);
  s.time = fraction;
  return r;
}

FemStepReport FemSolver::step() {
  Impl& s = *impl_;
  require(!s.opt.is_static, "step on a static FEM solver");
  const double h = s.opt.time_step;
  const Points x_old = s.x;
  s.x_tilde = s.x + h * s.v;
  for (long a = 0; a < s.nodes; ++a)
    if (s.kind[size_t(a)] == 0) s.x.row(a) = s.x_tilde.row(a);
  s.place_driven(s.time + h);
  FemStepReport r = s.newton();
  s.v = (s.x - x_old) / h;
  s.time += h;
  double kinetic = 0;
  for (long e = 0; e < s.elements; ++e) {
    Eigen::Matrix<double, 10, 3> ve;
    for (int a = 0; a < 10; ++a) ve.row(a) = s.v.row(s.mesh.elements(e, a));
    kinetic += 0.5 * s.elem_density(e) * s.elem_volume(e) * (ve.transpose() * s.mass_ref * ve).trace();
  }
  r.kinetic_energy = kinetic;
  return r;
}

Points FemSolver::positions(const Points& rest) const {
  const Impl& s = *impl_;
  const TetLocator& locator = s.locator();
  Points out(rest.rows(), 3);
  tbb::parallel_for(tbb::blocked_range<long>(0, rest.rows(), 256), [&](const tbb::blocked_range<long>& r) {
    for (long i = r.begin(); i < r.end(); ++i) {
      const TetLocation loc = locator.locate(rest.row(i).transpose());
      const Eigen::Matrix<double, 10, 1> N = shape_values(loc.barycentric);
      Eigen::RowVector3d p = Eigen::RowVector3d::Zero();
      for (int a = 0; a < 10; ++a) p += N(a) * s.x.row(s.mesh.elements(loc.tet, a));
      out.row(i) = p;
    }
  });
  return out;
}

const QuadraticTetMesh& FemSolver::mesh() const { return impl_->mesh; }
Points FemSolver::deformed_nodes() const { return impl_->x; }
long FemSolver::free_dofs() const {
  long n = 0;
  for (int k : impl_->kind) n += k == 0;
  return 3 * n;
}
double FemSolver::volume() const { return impl_->elem_volume.sum(); }
double FemSolver::time() const { return impl_->time; }
double FemSolver::elastic_energy() const { return impl_->elastic(impl_->x); }

double FemSolver::objective(const Points& X, Points* gradient) {
  Impl& s = *impl_;
  require(X.rows() == s.nodes, "objective: wrong number of node positions");
  if (!s.pattern_ready) s.build_pattern();
  if (!s.opt.is_static && s.x_tilde.rows() != s.nodes) s.x_tilde = s.x + s.opt.time_step * s.v;
  if (gradient) {
    const VectorX g = s.assemble(X, false, false);
    *gradient = Points::Zero(s.nodes, 3);
    for (long a = 0; a < s.nodes; ++a)
      if (s.free_index[size_t(a)] >= 0) gradient->row(a) = g.segment<3>(3 * s.free_index[size_t(a)]).transpose();
  }
  return s.total(X);
}

}  // namespace freeform::fem
