#include "freeform/sim/simulator.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <sstream>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/modes/pressure_space.hpp"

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

/// Copies the lower triangle of a square matrix onto its upper one.
void mirror_lower(MatrixX& H) {
  for (long j = 0; j < H.cols(); ++j)
    for (long i = 0; i < j; ++i) H(i, j) = H(j, i);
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
  SkinnedPoints cub;  // with B
  std::vector<NeoHookean> material;
  MatrixX hessian_mu;  // 4n x 4n, sum_p w_p mu_p B_p B_p^T: the constant part of the elastic Hessian
  // locking-free volumetric term (pressure_space.hpp), active when `pressure` is not empty:
  // Psi = Psi_dev(F) + 1/2 lambda (Pi J - 1)^2, Psi_dev the same law with lambda = 0
  modes::PressureSpace pressure;
  modes::PressureSpace stored_pressure;  // the mode file's (/pressure), empty in older files
  long stored_pressure_modes = 0;        // the file's m, for which /pressure has the default degree
  std::vector<NeoHookean> deviatoric;
  MatrixX phi;         // P x K, the pressure functions at the cubature points
  MatrixX GinvPhiT;    // K x P, G^-1 Phi^T with G = Phi^T W Phi (W: cubature weights)
  MatrixX A_vol;       // K x K, Phi^T diag(w lambda) Phi
  VectorX cub_lambda;  // P
  Eigen::LDLT<MatrixX> G_ldlt;
  MatrixX mass;       // M_A
  VectorX gravity_moment;  // sum rho V a_q
  HandleMatrix pull_term;  // sum f_i a_i^T (3 x 4n), at load fraction 1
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
  /// sum_p B_p H_p B_p^T for per-point 9 x 9 Hessians (already weighted), block by block:
  /// block (r, r') = sum_p B_p Hs_p B_p^T with Hs_p(s, s') = H_p(r + 3s, r' + 3s'), as one large
  /// product [B_p Hs_p]_p [B_p]_p^T per block instead of P small ones. Used for projected Hessians.
  void generic_elastic_hessian(const std::vector<Mat9>& hessians, MatrixX& H) const {
    const long P = cub.size();
    H.setZero(3 * N4, 3 * N4);
    MatrixX T(N4, 3 * P);
    for (int r = 0; r < 3; ++r)
      for (int rr = r; rr < 3; ++rr) {
        for (long p = 0; p < P; ++p) {
          const Mat9& Hp = hessians[size_t(p)];
          Mat3 Hs;
          for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) Hs(a, b) = Hp(r + 3 * a, rr + 3 * b);
          T.middleCols<3>(3 * p).noalias() = cub.B.middleCols<3>(3 * p) * Hs;
        }
        H.block(r * N4, rr * N4, N4, N4).noalias() = T * cub.B.transpose();
      }
    for (int r = 0; r < 3; ++r)
      for (int rr = r + 1; rr < 3; ++rr) H.block(rr * N4, r * N4, N4, N4) = H.block(r * N4, rr * N4, N4, N4).transpose();
  }

  /// The exact (unprojected) elastic Hessian from the structure every law here shares
  /// (neo_hookean.hpp): d^2 Psi = mu I + beta g g^T + c d^2 J, g = vec(cof F). Per point (weights
  /// folded into beta and c), for the 3 x 3 grid of 4n x 4n blocks (r, r'):
  ///  - mu I is constant, sum_p w_p mu_p B_p B_p^T on the diagonal blocks (hessian_mu, set up once);
  ///  - beta g g^T is rank one: U_r U_r'^T with column p of U_r = sqrt(beta_p) B_p cof_p(r, :)^T;
  ///  - d^2 J(r + 3s, r' + 3t) = eps_{r r' q} eps_{s t u} F(q, u) has no diagonal blocks, and its
  ///    (r, r') block is the skew matrix -eps_{r r' q} c [F(q, :)]_x, rank two: with a, b
  ///    orthonormal and a x b along v = F(q, :), [v]_x = |v| (b a^T - a b^T), so the block is
  ///    [S_b, B a] [B a, -S_b]^T (S_b = the scaled B_p b).
  /// So a diagonal block is one product of inner size P and an off-diagonal one of 3P, against
  /// 3P for every block of generic_elastic_hessian (about 2/3 of its flops, and no 9 x 9 matrices).
  /// Eigen's symmetric rank update was measured no faster than the full products here.
  void structured_elastic_hessian(const std::vector<Mat3>& Fs, const std::vector<Mat3>& cofs, const VectorX& beta,
                                  const VectorX& c, MatrixX& H) const {
    const long P = cub.size();
    H.resize(3 * N4, 3 * N4);
    std::array<MatrixX, 3> U;  // U_r, N4 x P
    for (int r = 0; r < 3; ++r) U[size_t(r)].resize(N4, P);
    for (long p = 0; p < P; ++p) {
      const auto Bp = cub.B.middleCols<3>(3 * p);
      const double s = std::sqrt(beta(p));
      for (int r = 0; r < 3; ++r) U[size_t(r)].col(p).noalias() = s * Bp.lazyProduct(cofs[size_t(p)].row(r).transpose());
    }
    for (int r = 0; r < 3; ++r) {
      H.block(r * N4, r * N4, N4, N4) = hessian_mu;
      H.block(r * N4, r * N4, N4, N4).noalias() += U[size_t(r)] * U[size_t(r)].transpose();
    }
    MatrixX L(N4, 3 * P), R(N4, 3 * P);  // block (r, r') = L R^T: [U_r, S_b, B a] [U_r', B a, -S_b]^T
    const int pairs[3][3] = {{0, 1, 2}, {0, 2, 1}, {1, 2, 0}};
    const double minus_eps[3] = {-1.0, 1.0, -1.0};
    for (int i = 0; i < 3; ++i) {
      const int r = pairs[i][0], rr = pairs[i][1], q = pairs[i][2];
      L.leftCols(P) = U[size_t(r)];
      R.leftCols(P) = U[size_t(rr)];
      for (long p = 0; p < P; ++p) {
        const auto Bp = cub.B.middleCols<3>(3 * p);
        const Eigen::Vector3d v = Fs[size_t(p)].row(q).transpose();
        const double norm = v.norm();
        if (norm == 0) {
          L.col(P + p).setZero();
          L.col(2 * P + p).setZero();
        } else {
          const Eigen::Vector3d n = v / norm, a = n.unitOrthogonal(), b = n.cross(a);
          L.col(P + p).noalias() = (minus_eps[i] * c(p) * norm) * Bp.lazyProduct(b);
          L.col(2 * P + p).noalias() = Bp.lazyProduct(a);
        }
        R.col(P + p) = L.col(2 * P + p);
        R.col(2 * P + p) = -L.col(P + p);
      }
      H.block(r * N4, rr * N4, N4, N4).noalias() = L * R.transpose();
      H.block(rr * N4, r * N4, N4, N4) = H.block(r * N4, rr * N4, N4, N4).transpose();
    }
  }

  double evaluate(const HandleMatrix& Zc, HandleMatrix* grad, MatrixX* hess, bool project, double* elastic_out = nullptr) const {
    const long P = cub.size();
    // F_p = I + Z B_p point by point, and the gradient sum_p w_p P_p B_p^T accumulated while B_p
    // is in cache: the wide B (4n x 3P) is read once per pass instead of once by a GEMM for Z B
    // and three times by GEMVs for the gradient. The 3-wide products are lazy (coefficient-wise,
    // vectorised): Eigen's GEMM path would pack its operands at every call (docs/benchmarks.md).
    const MatrixX Zt = Zc.transpose();  // 4n x 3
    auto deformation = [&](long p) -> Mat3 {
      return Mat3::Identity() + Zt.transpose().lazyProduct(cub.B.middleCols<3>(3 * p));
    };
    Eigen::Matrix<double, Eigen::Dynamic, 3> grad_t;  // the gradient's transpose, 4n x 3
    if (grad) grad_t.setZero(N4, 3);
    auto add_stress = [&](long p, const Mat3& wP) {
      grad_t.noalias() += cub.B.middleCols<3>(3 * p).lazyProduct(wP.transpose());
    };
    double elastic = 0;
    std::vector<Mat3> Fs(static_cast<size_t>(P)), cofs(static_cast<size_t>(P));
    // the exact Hessian from its parts (structured_elastic_hessian); projection needs the 9 x 9s
    std::vector<Mat9> hessians;
    if (hess && project) hessians.resize(size_t(P));
    VectorX rank_one(hess ? P : 0), curvature(hess ? P : 0);
    const bool mixed = !pressure.empty();
    MatrixX Ytilde;  // K x 3 N4: G^-1 Y of the mixed volumetric term
    if (!mixed) {
      for (long p = 0; p < P; ++p) {
        const Mat3 F = deformation(p);
        const double w = cubature.weights(p);
        const NeoHookean& nh = material[size_t(p)];
        elastic += w * nh.energy(F);
        if (grad) add_stress(p, w * nh.stress(F));
        if (hess && project) hessians[size_t(p)] = w * nh.projected_hessian(F);
        if (hess && !project) {
          Fs[size_t(p)] = F;
          cofs[size_t(p)] = NeoHookean::cofactor(F);
          rank_one(p) = w * nh.lambda_bar();
          curvature(p) = w * nh.lambda_bar() * (F.determinant() - nh.gamma());
        }
      }
    } else {
      // deviatoric part pointwise; 1/2 lambda (pi - 1)^2 with pi = Phi G^-1 Phi^T W J, whose
      // derivative in J_q is w_q * ptil_q, ptil = Phi G^-1 Phi^T r, r = w lambda (pi - 1)
      const long K = pressure.size();
      // With the Hessian, Y_k = sum_q phi_qk w_q dJ_q/dz (its low-rank part) is accumulated in the
      // same pass that forms F, while B_q is in cache, as axpys into a K x 3N4 block that stays in
      // cache too (measured faster than a GEMM per chunk of points); the pressure part
      // of the gradient is then sum_k t_k Y_k (t = G^-1 Phi^T r), so B is read once.
      // Without the Hessian, reading B twice is cheaper than accumulating Y (the fitted cubature's
      // B is in cache; the full quadrature's streams twice from memory: 1.7x the pointwise gradient,
      // against 1.8x with Y, ffbench_sim --volumetric-cost).
      const bool fused = hess != nullptr;
      RowMatrixX Y;  // K x 3 N4: a point adds phi_qk vec(w_q dJ_q/dZ) to row k (contiguous axpys)
      if (fused) Y.setZero(K, 3 * N4);
      VectorX dJ(fused ? N4 : 0);
      VectorX J(P);
      for (long p = 0; p < P; ++p) {
        const Mat3& F = Fs[size_t(p)] = deformation(p);
        J(p) = F.determinant();
        cofs[size_t(p)] = NeoHookean::cofactor(F);
        const double w = cubature.weights(p);
        elastic += w * deviatoric[size_t(p)].energy(F);
        if (!fused) continue;
        if (grad) add_stress(p, w * deviatoric[size_t(p)].stress(F));
        const Mat3 wc = w * cofs[size_t(p)];
        const auto Bp = cub.B.middleCols<3>(3 * p);
        for (int rr = 0; rr < 3; ++rr) {  // row rr of w_q dJ_q/dZ = w_q cof_q B_q^T
          dJ.noalias() = Bp * wc.row(rr).transpose();
          for (long k = 0; k < K; ++k) Y.row(k).segment(rr * N4, N4).noalias() += phi(p, k) * dJ.transpose();
        }
      }
      const VectorX pi = phi * (GinvPhiT * cubature.weights.cwiseProduct(J));
      const VectorX r = cubature.weights.cwiseProduct(cub_lambda).cwiseProduct((pi.array() - 1.0).matrix());
      elastic += 0.5 * r.dot(pi - VectorX::Ones(P));
      const VectorX t = GinvPhiT * r;
      const VectorX ptil = phi * t;
      if (fused && grad) {
        const VectorX pressure_force = Y.transpose() * t;
        for (int rr = 0; rr < 3; ++rr) grad_t.col(rr) += pressure_force.segment(rr * N4, N4);
      }
      for (long p = 0; p < P; ++p) {
        if (!grad && !hess) break;
        const Mat3& F = Fs[size_t(p)];
        const double w = cubature.weights(p);
        if (grad && !fused) add_stress(p, w * (deviatoric[size_t(p)].stress(F) + ptil(p) * cofs[size_t(p)]));
        if (hess) {
          // d^2 Psi_dev + ptil d^2 J (Psi_dev: lambda_bar = mu, gamma = 2)
          const double mu = deviatoric[size_t(p)].mu;
          const double c = mu * (J(p) - 2.0) + ptil(p);
          rank_one(p) = w * mu;
          curvature(p) = w * c;
          if (project) {
            Eigen::Matrix<double, 9, 1> g;
            for (int k = 0; k < 3; ++k) g.segment<3>(3 * k) = cofs[size_t(p)].col(k);
            const Mat9 H = mu * (Mat9::Identity() + g * g.transpose()) + c * NeoHookean::determinant_hessian(F);
            const Eigen::SelfAdjointEigenSolver<Mat9> eig(H);
            hessians[size_t(p)] = w * (eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).asDiagonal() * eig.eigenvectors().transpose());
          }
        }
      }
      // Gauss-Newton-exact low-rank part of the Hessian: (G^-1 Y)^T A (G^-1 Y)
      if (hess) Ytilde = G_ldlt.solve(Y);
    }
    if (elastic_out) *elastic_out = elastic;
    double E = elastic;
    if (grad) *grad = grad_t.transpose();
    if (hess) {
      if (project) generic_elastic_hessian(hessians, *hess);
      else structured_elastic_hessian(Fs, cofs, rank_one, curvature, *hess);
      if (mixed) hess->noalias() += Ytilde.transpose() * (A_vol * Ytilde);
    }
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
    HandleMatrix L = load * (options.gravity * gravity_moment.transpose() + pull_term);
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
      evaluate(Z, nullptr, &H, attempt >= 1);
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

  StepReport newton() {
    StepReport report;
    const std::vector<char> fixed = fixed_mask();
    apply_driven(Z);
    const bool reuse = inertia && options.solver.reuse_hessian;
    if (!reuse) have_factor = false;
    HandleMatrix G(3, N4);
    double E = evaluate(Z, &G, nullptr, false);
    auto clear_fixed = [&](HandleMatrix& M) { zero_fixed(M, fixed); };
    clear_fixed(G);
    report.initial_gradient_norm = G.norm();
    double previous_gnorm = report.initial_gradient_norm;
    const double relative = options.solver.tolerance > 0 ? options.solver.tolerance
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
      double move = (D * cub.a).colwise().norm().maxCoeff();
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
        if (!refactor(fixed, report)) break;
        fresh = true;
        D = direction();
        move = (D * cub.a).colwise().norm().maxCoeff();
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
      const double step_move = (step * cub.a).colwise().norm().maxCoeff();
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

  /// The locking-free volumetric term (pressure_space.hpp) when the options ask for it and
  /// the material has a volumetric part.
  void setup_volumetric() {
    const std::string& mode = options.solver.volumetric;
    require(mode == "auto" || mode == "projected" || mode == "pointwise",
            "volumetric must be auto, projected or pointwise (got '" + mode + "')");
    if (mode == "pointwise") return;
    // "auto" projects with the full quadrature and with a fitted cubature (which integrates the
    // full quadrature's forces), not with a coarsened grid: that one already under-integrates the
    // energy, and with the projection on top the beam came out too soft at m >= 32
    // (docs/locking.md has the measurements)
    if (mode == "auto" && !cubature.fitted && cubature.coarsening > 1) return;
    double lambda_max = 0;
    for (const NeoHookean& nh : material) lambda_max = std::max(lambda_max, nh.lambda);
    if (lambda_max <= 0) return;  // nu = 0: nothing to project, results identical to pointwise
    const int degree = options.solver.pressure_degree >= 0 ? options.solver.pressure_degree : modes::default_pressure_degree(m);
    // the space ffbuild stored (/pressure) when the run uses the file's m modes and the default
    // degree; otherwise the stored frame with the functions of the degree asked for (and for
    // files written before ffbuild stored it, the same frame computed from the stored quadrature)
    if (!stored_pressure.empty() && m == stored_pressure_modes && options.solver.pressure_degree < 0)
      pressure = stored_pressure;
    else
      pressure = modes::with_degree(stored_pressure.empty() ? modes::pressure_frame(quad_points, quad_volumes) : stored_pressure,
                                    degree);
    phi = pressure.evaluate(cubature.positions);
    const MatrixX G = phi.transpose() * cubature.weights.asDiagonal() * phi;
    G_ldlt.compute(G);
    const VectorX d = G_ldlt.vectorD();
    require(G_ldlt.info() == Eigen::Success && d.minCoeff() > 1e-12 * d.maxCoeff(),
            "the pressure space (" + std::to_string(pressure.size()) + " functions) is not resolved by the " +
                std::to_string(cubature.size()) + " cubature points; use more cubature points, a lower pressure degree or "
                "volumetric = pointwise");
    GinvPhiT = G_ldlt.solve(phi.transpose());
    cub_lambda.resize(cubature.size());
    deviatoric.clear();
    for (long p = 0; p < cubature.size(); ++p) {
      cub_lambda(p) = material[size_t(p)].lambda;
      deviatoric.push_back({0.0, material[size_t(p)].mu});
    }
    A_vol = phi.transpose() * cubature.weights.cwiseProduct(cub_lambda).asDiagonal() * phi;
  }

  /// hessian_mu (structured_elastic_hessian), in chunks of points so that memory stays small.
  void setup_hessian_mu() {
    require(cubature.weights.size() == 0 || cubature.weights.minCoeff() >= 0, "the cubature has a negative weight");
    hessian_mu.setZero(N4, N4);
    const long P = cub.size(), chunk = 4096;
    for (long start = 0; start < P; start += chunk) {
      const long len = std::min(chunk, P - start);
      MatrixX Bs = cub.B.middleCols(3 * start, 3 * len);
      for (long i = 0; i < len; ++i) Bs.middleCols<3>(3 * i) *= std::sqrt(cubature.weights(start + i) * material[size_t(start + i)].mu);
      hessian_mu.selfadjointView<Eigen::Lower>().rankUpdate(Bs);
    }
    mirror_lower(hessian_mu);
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
  if (chosen == "fitted" && !ms.cubature.empty() && ms.cubature.modes == s.m && fs == stored_settings) {
    // the rule ffbuild fitted for exactly these modes and settings
    s.cubature.coarsening = 0;
    s.cubature.fitted = true;
    s.cubature.source = ms.cubature.source;
    s.cubature.weights = ms.cubature.weights;
    s.cubature.positions.resize(long(ms.cubature.source.size()), 3);
    for (size_t i = 0; i < ms.cubature.source.size(); ++i) s.cubature.positions.row(long(i)) = s.quad_points.row(ms.cubature.source[i]);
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
  for (long q : s.cubature.source) s.material.push_back(quad_material[size_t(q)]);
  s.cub = skin_points(s.cubature.positions, s.basis.evaluate(s.cubature.positions, s.m, true), true);
  s.setup_volumetric();
  s.setup_hessian_mu();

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

StepReport Simulator::solve_static(double fraction) {
  Impl& s = *impl_;
  require(!s.inertia, "solve_static() is for static simulators (SimulatorOptions::is_static)");
  s.load = fraction;
  s.time = fraction;
  s.have_factor = false;
  return s.newton();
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
