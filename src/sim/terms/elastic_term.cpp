// Definitions behind sim/terms/elastic_term.hpp.
#include "freeform/sim/terms/elastic_term.hpp"

#include <Eigen/Eigenvalues>

#include <array>
#include <cmath>
#include <string>

#include "freeform/core/error.hpp"

#include <tbb/parallel_for.h>

namespace freeform::sim {

ElasticTerm::ElasticTerm(const Cubature& rule, std::vector<NeoHookean> material, const modes::SkinningBasis& basis, long m)
    : rule_(rule), material_(std::move(material)) {
  require(long(material_.size()) == rule_.size(), "ElasticTerm: one material per cubature point");
  require(rule_.weights.size() == 0 || rule_.weights.minCoeff() >= 0, "the cubature has a negative weight");
  points_ = skin_points(rule_.positions, basis.evaluate(rule_.positions, m, true), true);
  N4_ = points_.a.rows();
  // hessian_mu_ in chunks of points, so that memory stays small
  hessian_mu_.setZero(N4_, N4_);
  const long P = points_.size(), chunk = 4096;
  for (long start = 0; start < P; start += chunk) {
    const long len = std::min(chunk, P - start);
    MatrixX Bs = points_.B.middleCols(3 * start, 3 * len);
    for (long i = 0; i < len; ++i) Bs.middleCols<3>(3 * i) *= std::sqrt(rule_.weights(start + i) * material_[size_t(start + i)].mu);
    hessian_mu_.selfadjointView<Eigen::Lower>().rankUpdate(Bs);
  }
  for (long j = 0; j < N4_; ++j)
    for (long i = 0; i < j; ++i) hessian_mu_(i, j) = hessian_mu_(j, i);
}

void ElasticTerm::set_pressure_space(const modes::PressureSpace& pressure) {
  pressure_ = pressure;
  phi_ = pressure_.evaluate(rule_.positions);
  const MatrixX G = phi_.transpose() * rule_.weights.asDiagonal() * phi_;
  G_ldlt_.emplace(G);
  const VectorX d = G_ldlt_->vectorD();
  require(G_ldlt_->info() == Eigen::Success && d.minCoeff() > 1e-12 * d.maxCoeff(),
          "the pressure space (" + std::to_string(pressure_.size()) + " functions) is not resolved by the " +
              std::to_string(rule_.size()) + " cubature points; use more cubature points, a lower pressure degree or "
              "solver.volumetric = pointwise");
  GinvPhiT_ = G_ldlt_->solve(phi_.transpose());
  lambda_.resize(rule_.size());
  deviatoric_.clear();
  for (long p = 0; p < rule_.size(); ++p) {
    lambda_(p) = material_[size_t(p)].lambda;
    deviatoric_.push_back({0.0, material_[size_t(p)].mu});
  }
  A_vol_ = phi_.transpose() * rule_.weights.cwiseProduct(lambda_).asDiagonal() * phi_;
}

/// sum_p B_p H_p B_p^T for per-point 9 x 9 Hessians (already weighted), block by block:
/// block (r, r') = sum_p B_p Hs_p B_p^T with Hs_p(s, s') = H_p(r + 3s, r' + 3s'), as one large
/// product [B_p Hs_p]_p [B_p]_p^T per block instead of P small ones. Used for projected Hessians.
void ElasticTerm::generic_hessian(const std::vector<Mat9>& hessians, MatrixX& H) const {
  const long P = points_.size();
  H.setZero(3 * N4_, 3 * N4_);
  MatrixX T(N4_, 3 * P);
  for (int r = 0; r < 3; ++r)
    for (int rr = r; rr < 3; ++rr) {
      for (long p = 0; p < P; ++p) {
        const Mat9& Hp = hessians[size_t(p)];
        Mat3 Hs;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) Hs(a, b) = Hp(r + 3 * a, rr + 3 * b);
        T.middleCols<3>(3 * p).noalias() = points_.B.middleCols<3>(3 * p) * Hs;
      }
      H.block(r * N4_, rr * N4_, N4_, N4_).noalias() = T * points_.B.transpose();
    }
  for (int r = 0; r < 3; ++r)
    for (int rr = r + 1; rr < 3; ++rr) H.block(rr * N4_, r * N4_, N4_, N4_) = H.block(r * N4_, rr * N4_, N4_, N4_).transpose();
}

/// The exact (unprojected) elastic Hessian from the structure every law here shares
/// (neo_hookean.hpp): d^2 Psi = mu I + beta g g^T + c d^2 J, g = vec(cof F). Per point (weights
/// folded into beta and c), for the 3 x 3 grid of 4n x 4n blocks (r, r'):
///  - mu I is constant, sum_p w_p mu_p B_p B_p^T on the diagonal blocks (hessian_mu_, set up once);
///  - beta g g^T is rank one: U_r U_r'^T with column p of U_r = sqrt(beta_p) B_p cof_p(r, :)^T;
///  - d^2 J(r + 3s, r' + 3t) = eps_{r r' q} eps_{s t u} F(q, u) has no diagonal blocks, and its
///    (r, r') block is the skew matrix -eps_{r r' q} c [F(q, :)]_x, rank two: with a, b
///    orthonormal and a x b along v = F(q, :), [v]_x = |v| (b a^T - a b^T), so the block is
///    S_b (B a)^T - (B a) S_b^T (S_b = the scaled B_p b): one product T = S_b (B a)^T, then T - T^T.
/// So a diagonal block is one product of inner size P and an off-diagonal one two, against
/// 3P for every block of generic_hessian (half its flops, and no 9 x 9 matrices).
/// Eigen's symmetric rank update was measured no faster than the full products here.
void ElasticTerm::structured_hessian(const std::vector<Mat3>& Fs, const std::vector<Mat3>& cofs, const VectorX& beta,
                                const VectorX& c, MatrixX& H) const {
  const long P = points_.size();
  H.resize(3 * N4_, 3 * N4_);
  std::array<MatrixX, 3> U;  // U_r, N4_ x P
  for (int r = 0; r < 3; ++r) U[size_t(r)].resize(N4_, P);
  for (long p = 0; p < P; ++p) {
    const auto Bp = points_.B.middleCols<3>(3 * p);
    const double s = std::sqrt(beta(p));
    for (int r = 0; r < 3; ++r) U[size_t(r)].col(p).noalias() = s * Bp.lazyProduct(cofs[size_t(p)].row(r).transpose());
  }
  for (int r = 0; r < 3; ++r) {
    H.block(r * N4_, r * N4_, N4_, N4_) = hessian_mu_;
    H.block(r * N4_, r * N4_, N4_, N4_).noalias() += U[size_t(r)] * U[size_t(r)].transpose();
  }
  MatrixX Sb(N4_, P), Ba(N4_, P), T(N4_, N4_);  // block (r, r') = U_r U_r'^T + T - T^T, T = S_b (B a)^T
  const int pairs[3][3] = {{0, 1, 2}, {0, 2, 1}, {1, 2, 0}};
  const double minus_eps[3] = {-1.0, 1.0, -1.0};
  for (int i = 0; i < 3; ++i) {
    const int r = pairs[i][0], rr = pairs[i][1], q = pairs[i][2];
    for (long p = 0; p < P; ++p) {
      const auto Bp = points_.B.middleCols<3>(3 * p);
      const Eigen::Vector3d v = Fs[size_t(p)].row(q).transpose();
      const double norm = v.norm();
      if (norm == 0) {
        Sb.col(p).setZero();
        Ba.col(p).setZero();
      } else {
        const Eigen::Vector3d n = v / norm, a = n.unitOrthogonal(), b = n.cross(a);
        Sb.col(p).noalias() = (minus_eps[i] * c(p) * norm) * Bp.lazyProduct(b);
        Ba.col(p).noalias() = Bp.lazyProduct(a);
      }
    }
    auto block = H.block(r * N4_, rr * N4_, N4_, N4_);
    block.noalias() = U[size_t(r)] * U[size_t(rr)].transpose();
    T.noalias() = Sb * Ba.transpose();
    block += T - T.transpose();
    H.block(rr * N4_, r * N4_, N4_, N4_) = H.block(r * N4_, rr * N4_, N4_, N4_).transpose();
  }
}


double ElasticTerm::evaluate(const HandleMatrix& Zc, HandleMatrix* grad, MatrixX* hess, bool project) const {
  const long P = points_.size();
  // H_p = F_p - I = Z B_p point by point (the density takes H: neo_hookean.hpp), and the gradient sum_p w_p P_p B_p^T accumulated while B_p
  // is in cache: the wide B (4n x 3P) is read once per pass instead of once by a GEMM for Z B
  // and three times by GEMVs for the gradient. The 3-wide products are lazy (coefficient-wise,
  // vectorised): Eigen's GEMM path would pack its operands at every call (docs/benchmarks.md).
  const MatrixX Zt = Zc.transpose();  // 4n x 3
  auto displacement_gradient = [&](long p) -> Mat3 {
    return Zt.transpose().lazyProduct(points_.B.middleCols<3>(3 * p));
  };
  // Points in fixed chunks, in parallel when there are several (the full quadrature's B streams
  // from memory, 64 MB on the beam at m = 32); each chunk sums its own energy, gradient and Y,
  // added in chunk order afterwards, so the result does not depend on the thread timing. A rule
  // of one chunk (fitted rules) sums exactly as a serial loop.
  const long chunks = (P + kChunk - 1) / kChunk;
  struct Part {
    double elastic = 0;
    Eigen::Matrix<double, Eigen::Dynamic, 3> grad_t;  // the gradient's transpose, 4n x 3
    RowMatrixX Y;
  };
  std::vector<Part> parts(static_cast<size_t>(chunks));
  auto for_chunks = [&](auto&& body) {
    auto run = [&](long ci) {
      Part& part = parts[size_t(ci)];
      if (grad && part.grad_t.size() == 0) part.grad_t.setZero(N4_, 3);
      body(part, ci * kChunk, std::min(P, (ci + 1) * kChunk));
    };
    if (chunks == 1) run(0);
    else tbb::parallel_for(0L, chunks, run);
  };
  auto add_stress = [&](Part& part, long p, const Mat3& wP) {
    part.grad_t.noalias() += points_.B.middleCols<3>(3 * p).lazyProduct(wP.transpose());
  };
  std::vector<Mat3> Fs(static_cast<size_t>(P)), cofs(static_cast<size_t>(P));
  // the exact Hessian from its parts (structured_hessian); projection needs the 9 x 9s
  std::vector<Mat9> hessians;
  if (hess && project) hessians.resize(size_t(P));
  VectorX rank_one(hess ? P : 0), curvature(hess ? P : 0);
  const bool mixed = !pressure_.empty();
  double extra = 0;  // the projected volumetric energy
  MatrixX Ytilde;    // K x 3 N4_: G^-1 Y of the mixed volumetric term
  VectorX pressure_force;
  if (!mixed) {
    for_chunks([&](Part& part, long begin, long end) {
      for (long p = begin; p < end; ++p) {
        const Mat3 H = displacement_gradient(p);
        const double w = rule_.weights(p);
        const NeoHookean& nh = material_[size_t(p)];
        part.elastic += w * nh.energy_of_displacement(H);
        if (grad) add_stress(part, p, w * nh.stress_of_displacement(H));
        if (!hess) continue;
        const Mat3 F = Mat3::Identity() + H;
        if (project) hessians[size_t(p)] = w * nh.projected_hessian(F);
        else {
          Fs[size_t(p)] = F;
          cofs[size_t(p)] = NeoHookean::cofactor(F);
          rank_one(p) = w * nh.lambda_bar();
          // lambda_bar (J - gamma) = lambda_bar (J - 1) - mu
          curvature(p) = w * (nh.lambda_bar() * NeoHookean::volume_change(H) - nh.mu);
        }
      }
    });
  } else {
    // deviatoric part pointwise; 1/2 lambda (pi - 1)^2 with pi = Phi G^-1 Phi^T W J, whose
    // derivative in J_q is w_q * ptil_q, ptil = Phi G^-1 Phi^T r, r = w lambda (pi - 1)
    const long K = pressure_.size();
    // With the Hessian, Y_k = sum_q phi_qk w_q dJ_q/dz (its low-rank part) is accumulated in the
    // same pass that forms F, while B_q is in cache, as axpys into a K x 3N4 block that stays in
    // cache too (measured faster than a GEMM per chunk of points); the pressure part
    // of the gradient is then sum_k t_k Y_k (t = G^-1 Phi^T r), so B is read once.
    // Without the Hessian, reading B twice is cheaper than accumulating Y (the fitted cubature's
    // B is in cache; the full quadrature's streams twice from memory: 1.7x the pointwise gradient,
    // against 1.8x with Y, ffbench_sim --volumetric-cost).
    const bool fused = hess != nullptr;
    VectorX dJ_rest(P);  // J - 1
    for_chunks([&](Part& part, long begin, long end) {
      if (fused) part.Y.setZero(K, 3 * N4_);  // a point adds phi_qk vec(w_q dJ_q/dZ) to row k (contiguous axpys)
      VectorX dJ(fused ? N4_ : 0);
      for (long p = begin; p < end; ++p) {
        const Mat3 H = displacement_gradient(p);
        const Mat3& F = Fs[size_t(p)] = Mat3::Identity() + H;
        dJ_rest(p) = NeoHookean::volume_change(H);
        cofs[size_t(p)] = NeoHookean::cofactor(F);
        const double w = rule_.weights(p);
        part.elastic += w * deviatoric_[size_t(p)].energy_of_displacement(H);
        if (!fused) continue;
        if (grad) add_stress(part, p, w * deviatoric_[size_t(p)].stress_of_displacement(H));
        const Mat3 wc = w * cofs[size_t(p)];
        const auto Bp = points_.B.middleCols<3>(3 * p);
        for (int rr = 0; rr < 3; ++rr) {  // row rr of w_q dJ_q/dZ = w_q cof_q B_q^T
          dJ.noalias() = Bp * wc.row(rr).transpose();
          for (long k = 0; k < K; ++k) part.Y.row(k).segment(rr * N4_, N4_).noalias() += phi_(p, k) * dJ.transpose();
        }
      }
    });
    // pi - 1 is the projection of J - 1 (the space holds the constants)
    const VectorX pi_rest = phi_ * (GinvPhiT_ * rule_.weights.cwiseProduct(dJ_rest));
    const VectorX r = rule_.weights.cwiseProduct(lambda_).cwiseProduct(pi_rest);
    extra = 0.5 * r.dot(pi_rest);
    const VectorX t = GinvPhiT_ * r;
    const VectorX ptil = phi_ * t;
    RowMatrixX Y;
    if (fused && chunks > 0) {
      Y = parts[0].Y;
      for (long ci = 1; ci < chunks; ++ci) Y += parts[size_t(ci)].Y;
      if (grad) pressure_force = Y.transpose() * t;
    }
    if (grad || hess)
      for_chunks([&](Part& part, long begin, long end) {
        for (long p = begin; p < end; ++p) {
          const Mat3& F = Fs[size_t(p)];
          const double w = rule_.weights(p);
          if (grad && !fused)
            add_stress(part, p, w * (deviatoric_[size_t(p)].stress_of_displacement(F - Mat3::Identity()) + ptil(p) * cofs[size_t(p)]));
          if (hess) {
            // d^2 Psi_dev + ptil d^2 J (Psi_dev: lambda_bar = mu, gamma = 2)
            const double mu = deviatoric_[size_t(p)].mu;
            const double c = mu * (dJ_rest(p) - 1.0) + ptil(p);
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
      });
    // Gauss-Newton-exact low-rank part of the Hessian: (G^-1 Y)^T A (G^-1 Y)
    if (hess) Ytilde = G_ldlt_->solve(Y);
  }
  double elastic = 0;
  for (const Part& part : parts) elastic += part.elastic;
  elastic += extra;
  if (grad) {
    Eigen::Matrix<double, Eigen::Dynamic, 3> grad_t = Eigen::Matrix<double, Eigen::Dynamic, 3>::Zero(N4_, 3);
    for (const Part& part : parts)
      if (part.grad_t.size()) grad_t += part.grad_t;
    if (pressure_force.size())
      for (int rr = 0; rr < 3; ++rr) grad_t.col(rr) += pressure_force.segment(rr * N4_, N4_);
    *grad = grad_t.transpose();
  }
  if (hess) {
    if (project) generic_hessian(hessians, *hess);
    else structured_hessian(Fs, cofs, rank_one, curvature, *hess);
    if (mixed) hess->noalias() += Ytilde.transpose() * (A_vol_ * Ytilde);
  }
  return elastic;
}

}  // namespace freeform::sim
