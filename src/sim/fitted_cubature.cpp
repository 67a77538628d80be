#include "freeform/sim/fitted_cubature.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <random>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/sim/nnls.hpp"
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim {

namespace {

constexpr double kOverfitRatio = 3;  // validation / tolerance above which a met fit is refitted

}  // namespace

Cubature fit_cubature(const Points& X, const VectorX& volumes, const VectorX& density, const std::vector<NeoHookean>& material,
                      const modes::SkinningBasis& basis, long m, double length, const CubatureFitSettings& settings,
                      CubatureFitReport* report, const modes::HandleWeights* at_points) {
  Stopwatch clock;
  const long Q = X.rows();
  require(Q > 0 && volumes.size() == Q && density.size() == Q && long(material.size()) == Q,
          "fit_cubature: the quadrature, its densities and its materials must have one entry per point");
  require(settings.tolerance > 0 && settings.candidates > 0 && settings.amplitude > 0,
          "cubature fit: tolerance, candidates and amplitude must be positive");
  const long n = m + basis.driven_handles(), N4 = 4 * n, D = 3 * N4;
  require(!at_points || (at_points->W.rows() == Q && at_points->W.cols() == basis.handles() &&
                         at_points->gradient.rows() == Q && at_points->gradient.cols() == 3 * basis.handles()),
          "fit_cubature: the weights given at the points must have a row per point and a column per handle (and gradients)");
  // the weights and gradients of the first m modes and the driven handles at some of the points
  auto weights_at = [&](const std::vector<long>& rows, long start, long len) {
    if (!at_points) {
      Points P(len, 3);
      for (long i = 0; i < len; ++i) P.row(i) = X.row(rows.empty() ? start + i : rows[size_t(i)]);
      return basis.evaluate(P, m, true);
    }
    const long all = basis.handles(), nd = basis.driven_handles();
    modes::HandleWeights w;
    w.W.resize(len, n);
    w.gradient.resize(len, 3 * n);
    for (long i = 0; i < len; ++i) {
      const long q = rows.empty() ? start + i : rows[size_t(i)];
      w.W.row(i).head(m) = at_points->W.row(q).head(m);
      w.W.row(i).tail(nd) = at_points->W.row(q).tail(nd);
      w.gradient.row(i).head(3 * m) = at_points->gradient.row(q).head(3 * m);
      w.gradient.row(i).tail(3 * nd) = at_points->gradient.row(q).segment(3 * (all - nd), 3 * nd);
    }
    return w;
  };

  // candidates: a seeded shuffle of the quadrature points, so they spread over the body
  std::vector<long> order(static_cast<size_t>(Q));
  std::iota(order.begin(), order.end(), 0L);
  std::mt19937 rng(settings.seed);
  std::shuffle(order.begin(), order.end(), rng);
  const long C = std::min(Q, settings.candidates);
  order.resize(size_t(C));
  std::sort(order.begin(), order.end());
  Points Xc(C, 3);
  for (long c = 0; c < C; ++c) Xc.row(c) = X.row(order[size_t(c)]);
  const SkinnedPoints cand = skin_points(Xc, weights_at(order, 0, C), true);
  std::vector<std::pair<const char*, double>> stages;
  auto stage = [&](const char* name) { stages.emplace_back(name, clock.seconds()); };
  stage("candidates");
  const double volume_scale = volumes.sum() / std::max(1e-300, [&] {
    double v = 0;
    for (long q : order) v += volumes(q);
    return v;
  }());

  // rest stiffness and mass over the candidates (only to shape the training poses)
  MatrixX K = MatrixX::Zero(D, D), MA = MatrixX::Zero(N4, N4);
  {
    // block (r, rr) of K is sum_c B_c Hs_c B_c^T with Hs_c(a, b) = V_c H_c(r + 3a, rr + 3b): one
    // product per block, the nine in parallel (each thread its own T)
    std::vector<Mat9> H(static_cast<size_t>(C));
    for (long c = 0; c < C; ++c) {
      const long q = order[size_t(c)];
      H[size_t(c)] = volume_scale * volumes(q) * material[size_t(q)].hessian(Mat3::Identity());
    }
    tbb::parallel_for(0, 9, [&](int k) {
      const int r = k / 3, rr = k % 3;
      MatrixX T(N4, 3 * C);
      for (long c = 0; c < C; ++c) {
        Mat3 Hs;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) Hs(a, b) = H[size_t(c)](r + 3 * a, rr + 3 * b);
        T.middleCols<3>(3 * c).noalias() = cand.B.middleCols<3>(3 * c) * Hs;
      }
      K.block(r * N4, rr * N4, N4, N4).noalias() = T * cand.B.transpose();
    });
    VectorX rv(C);
    for (long c = 0; c < C; ++c) rv(c) = volume_scale * volumes(order[size_t(c)]) * density(order[size_t(c)]);
    MA.noalias() = cand.a * rv.asDiagonal() * cand.a.transpose();
  }
  K = 0.5 * (K + K.transpose());
  MatrixX M = MatrixX::Zero(D, D);
  const double mass_floor = 1e-12 * MA.diagonal().maxCoeff();
  for (int r = 0; r < 3; ++r) {
    M.block(r * N4, r * N4, N4, N4) = MA;
    M.block(r * N4, r * N4, N4, N4).diagonal().array() += mass_floor;
  }
  stage("rest stiffness");
  const Eigen::GeneralizedSelfAdjointEigenSolver<MatrixX> eig(K, M);
  stage("eigenpairs");
  require(eig.info() == Eigen::Success, "cubature fit: the reduced rest stiffness could not be diagonalised");
  const VectorX lam = eig.eigenvalues();
  const double lam_max = lam.cwiseAbs().maxCoeff();
  std::vector<long> elastic;  // non-rigid directions, softest first
  for (long k = 0; k < D; ++k)
    if (lam(k) > 1e-8 * lam_max) elastic.push_back(k);
  require(!elastic.empty(), "cubature fit: the reduced space has no elastic deformation");

  // Forces are compared in the metric of the displacement error they cause, df^T K^+ df =
  // sum_k (v_k . df)^2 / lambda_k, truncated to the softest directions: rows are
  // v_k . f / sqrt(lambda_k) for the `directions` softest k, so many poses fit in few rows.
  const long directions = std::min<long>(long(elastic.size()), 96);
  MatrixX Wp(D, directions);
  for (long k = 0; k < directions; ++k)
    Wp.col(k) = eig.eigenvectors().col(elastic[size_t(k)]) / std::sqrt(lam(elastic[size_t(k)]));
  const int poses = settings.poses > 0 ? settings.poses : int(std::clamp<long>(6000 / (directions + 1), 16, 64));
  auto make_poses = [&](unsigned seed) {
    std::mt19937 g(seed);
    std::normal_distribution<double> normal;
    std::vector<HandleMatrix> out;
    for (int s = 0; s < poses; ++s) {
      VectorX z = VectorX::Zero(D);
      if (s % 2 == 0) {  // one of the softest modes
        z = eig.eigenvectors().col(elastic[size_t((s / 2) % std::min<long>(6, long(elastic.size())))]);
      } else {
        for (long k : elastic) z += normal(g) / std::sqrt(lam(k)) * eig.eigenvectors().col(k);
      }
      HandleMatrix Z(3, N4);
      for (long r = 0; r < 3; ++r) Z.row(r) = z.segment(r * N4, N4).transpose();
      const double umax = (Z * cand.a).colwise().norm().maxCoeff();
      // log-spaced amplitudes from 1% of L to settings.amplitude
      const double t = poses > 1 ? double(s) / double(poses - 1) : 1.0;
      const double amp = length * 0.01 * std::pow(settings.amplitude / 0.01, t);
      if (umax > 0) Z *= amp / umax;
      out.push_back(Z);
    }
    return out;
  };
  const std::vector<HandleMatrix> train = make_poses(settings.seed), check = make_poses(settings.seed + 7919);

  // rows: per pose its projected force and its energy, then one volume row
  const long rows_per_pose = directions + 1, R = poses * rows_per_pose + 1;
  // projected force of candidate p: sum_{r,s} P_p(r, s) Qr(3p + s, :), Qr = B^T Wp_r
  // (Qp: directions x 9 per candidate, column 3r + s of point p at 9p + 3r + s, so that a point's
  // projections of all poses' stresses are one small product Qp [vec P_pose ...])
  MatrixX Qp(directions, 9 * C);
  tbb::parallel_for(0L, 3L, [&](long r) {
    const MatrixX Qr = Wp.middleRows(r * N4, N4).transpose() * cand.B;
    for (long p = 0; p < C; ++p) Qp.middleCols<3>(9 * p + 3 * r) = Qr.middleCols<3>(3 * p);
  });
  MatrixX A(R, C);
  MatrixX A_check(R, C);
  VectorX b = VectorX::Zero(R), b_check = VectorX::Zero(R);
  MatrixX Zall(6 * poses, N4);  // rows 3s..3s+2: training pose s/2 (s even) or check pose s/2 (s odd)
  for (int s = 0; s < 2 * poses; ++s) Zall.middleRows<3>(3 * s) = s % 2 == 0 ? train[size_t(s / 2)] : check[size_t(s / 2)];
  // candidates in chunks in parallel, all poses at once: F of every pose is one product with the
  // stacked handle matrices, and each point's projections of every pose are one product (each
  // chunk writes its own columns of A and A_check)
  tbb::parallel_for(tbb::blocked_range<long>(0, C, 64), [&](const tbb::blocked_range<long>& range) {
    const long c0 = range.begin(), len = range.end() - range.begin();
    MatrixX ZB;
    ZB.noalias() = Zall * cand.B.middleCols(3 * c0, 3 * len);  // 6 poses x 3 len
    MatrixX stresses(9, 2 * poses), projected(directions, 2 * poses);
    for (long i = 0; i < len; ++i) {
      const long p = c0 + i;
      const NeoHookean& nh = material[size_t(order[size_t(p)])];
      for (int s = 0; s < 2 * poses; ++s) {
        const Mat3 F = Mat3::Identity() + ZB.block<3, 3>(3 * s, 3 * i);
        const Mat3 P = nh.stress(F);
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) stresses(3 * r + c, s) = P(r, c);
        (s % 2 == 0 ? A : A_check)((s / 2) * rows_per_pose + directions, p) = nh.energy(F);
      }
      projected.noalias() = Qp.middleCols<9>(9 * p) * stresses;
      for (int s = 0; s < 2 * poses; ++s)
        (s % 2 == 0 ? A : A_check).col(p).segment((s / 2) * rows_per_pose, directions) = projected.col(s);
    }
  });
  A.row(R - 1).setOnes();
  A_check.row(R - 1).setOnes();
  stage("candidate samples");
  // targets: the full quadrature (the basis with gradients at every point), in chunks in
  // parallel, each summing into its own targets, added in chunk order afterwards (so the fit
  // does not depend on the thread timing)
  const long chunk = 1024, chunks = (Q + chunk - 1) / chunk;
  std::vector<VectorX> parts(static_cast<size_t>(2 * chunks));
  tbb::parallel_for(0L, chunks, [&](long ci) {
    const long start = ci * chunk;
    VectorX& b_part = parts[size_t(2 * ci)];
    VectorX& b_check_part = parts[size_t(2 * ci + 1)];
    b_part.setZero(R);
    b_check_part.setZero(R);
    const long len = std::min(chunk, Q - start);
    const Points Xq = X.middleRows(start, len);
    const SkinnedPoints sp = skin_points(Xq, weights_at({}, start, len), true);
    const VectorX v = volumes.segment(start, len);
    VectorX energies(2 * poses);
    // summed forces sum_q V_q P_q B_q^T for all poses at once: the poses' handle matrices
    // stacked (3 x 2 poses rows) make F and the force two wide products instead of two thin
    // ones per pose (3 rows each, far below what a matrix product needs to run at speed)
    MatrixX ZB;
    ZB.noalias() = Zall * sp.B;  // 6 poses x 3 len
    for (int s = 0; s < 2 * poses; ++s) {
      double energy = 0;
      for (long i = 0; i < len; ++i) {
        const Mat3 F = Mat3::Identity() + ZB.block<3, 3>(3 * s, 3 * i);
        const NeoHookean& nh = material[size_t(start + i)];
        energy += v(i) * nh.energy(F);
        ZB.block<3, 3>(3 * s, 3 * i) = v(i) * nh.stress(F);  // ZB now holds V P
      }
      energies(s) = energy;
    }
    MatrixX fz;
    fz.noalias() = ZB * sp.B.transpose();  // 6 poses x N4
    MatrixX f(D, 2 * poses);  // column s: pose s's force, flattened as the rows of Z
    for (int s = 0; s < 2 * poses; ++s)
      for (long r = 0; r < 3; ++r) f.col(s).segment(r * N4, N4) = fz.row(3 * s + r).transpose();
    const MatrixX projected = Wp.transpose() * f;
    for (int s = 0; s < 2 * poses; ++s) {
      VectorX& bb = s % 2 == 0 ? b_part : b_check_part;
      const int pose = s / 2;
      bb.segment(pose * rows_per_pose, directions) += projected.col(s);
      bb(pose * rows_per_pose + directions) += energies(s);
    }
  });
  for (long ci = 0; ci < chunks; ++ci) {
    b += parts[size_t(2 * ci)];
    b_check += parts[size_t(2 * ci + 1)];
  }
  b(R - 1) = b_check(R - 1) = volumes.sum();
  stage("targets");
  // every pose's force block and energy, and the volume, weigh the same
  for (int which = 0; which < 2; ++which) {
    MatrixX& AA = which == 0 ? A : A_check;
    VectorX& bb = which == 0 ? b : b_check;
    for (int s = 0; s < poses; ++s) {
      const double fs = bb.segment(s * rows_per_pose, directions).norm(), es = std::abs(bb(s * rows_per_pose + directions));
      if (fs > 0) {
        AA.middleRows(s * rows_per_pose, directions) /= fs;
        bb.segment(s * rows_per_pose, directions) /= fs;
      }
      if (es > 0) {
        AA.row(s * rows_per_pose + directions) /= es;
        bb(s * rows_per_pose + directions) /= es;
      }
    }
    AA.row(R - 1) /= bb(R - 1);
    bb(R - 1) = 1;
  }

  const long max_points = settings.max_points > 0 ? settings.max_points : 40 * n;
  const Eigen::MatrixXf A_float = A.cast<float>();
  auto validation_of = [&](const GreedyNnlsResult& f) {
    VectorX sum = VectorX::Zero(R);
    for (size_t i = 0; i < f.columns.size(); ++i) sum.noalias() += f.weights(long(i)) * A_check.col(f.columns[i]);
    return (sum - b_check).norm() / b_check.norm();
  };
  double tolerance = settings.tolerance;
  GreedyNnls greedy(A_float, b);
  GreedyNnlsResult fit = greedy.fit(tolerance, max_points);
  double validation = validation_of(fit);
  // A rule that meets the tolerance on its training poses but misses fresh ones by over 3x is
  // fitted to those poses, not to the subspace (the udon splat: 4.6e-3 against 3.6e-2, and its
  // dynamics 10-20% off the full quadrature's): tighten the training tolerance and continue the
  // same greedy fit (the beam's rules miss by 2.0x / 2.6x at m = 16 / 32 and track the full
  // quadrature within millimetres).
  for (int round = 0; round < 3 && validation > kOverfitRatio * settings.tolerance && fit.relative_residual <= tolerance &&
                      long(fit.columns.size()) < max_points;
       ++round) {
    tolerance *= std::max(0.1, settings.tolerance / validation);
    fit = greedy.fit(tolerance, max_points);
    validation = validation_of(fit);
  }
  require(!fit.columns.empty(), "cubature fit selected no points (the training forces are all zero?)");
  stage("greedy NNLS");
  {
    std::string line;
    double before = 0;
    for (const auto& [name, at] : stages) {
      line += fmt::format(" {} {:.3f}s", name, at - before);
      before = at;
    }
    logger()->debug("cubature fit of {} rows x {} candidates:{}", R, C, line);
  }

  Cubature cub;
  const long P = long(fit.columns.size());
  cub.positions.resize(P, 3);
  cub.weights.resize(P);
  cub.coarsening = 0;
  cub.fitted = true;
  for (long i = 0; i < P; ++i) {
    const long c = fit.columns[size_t(i)];
    cub.positions.row(i) = Xc.row(c);
    cub.weights(i) = fit.weights(i);
    cub.source.push_back(order[size_t(c)]);
  }
  if (report) {
    report->points = P;
    report->poses = poses;
    report->candidates = C;
    report->training_residual = fit.relative_residual;
    report->validation_residual = validation;
    report->seconds = clock.seconds();
  }
  if (4 * P > Q) {
    // a small body: the rule would keep more than a quarter of the quadrature, so the
    // quadrature itself costs about as much per step and is exact
    Cubature full;
    full.positions = X;
    full.weights = volumes;
    full.source.resize(static_cast<size_t>(Q));
    std::iota(full.source.begin(), full.source.end(), 0L);
    full.coarsening = 1;
    if (report) {
      report->points = Q;
      report->full_quadrature = true;
      report->training_residual = report->validation_residual = 0;
    }
    return full;
  }
  return cub;
}

std::vector<NeoHookean> quadrature_materials(const modes::ModeSet& ms) {
  std::vector<NeoHookean> out;
  out.reserve(size_t(ms.quadrature.size()));
  for (long q = 0; q < ms.quadrature.size(); ++q) out.push_back({ms.materials.lame(q, 0), ms.materials.lame(q, 1)});
  return out;
}

std::string cubature_fit_warning(const CubatureFitReport& report, double tolerance) {
  if (report.full_quadrature || report.validation_residual <= 10 * tolerance) return "";
  return fmt::format("the fitted cubature ({} points) integrates fresh poses' forces to {:.2e} only (trained to {:.0e}); "
                     "ffsim: set the object's cubature to full or grid, or raise cubature_points",
                     report.points, report.validation_residual, tolerance);
}

CubatureFitReport store_fitted_cubature(modes::ModeSet& ms, const modes::HandleWeights* at_quadrature) {
  const CubatureFitSettings settings;
  CubatureFitReport report;
  const double length = ms.bounding_length > 0 ? ms.bounding_length : 1.0;
  const Cubature c = fit_cubature(ms.quadrature.points, ms.quadrature.volumes, ms.materials.density, quadrature_materials(ms),
                                  ms.basis, ms.basis.modes(), length, settings, &report, at_quadrature);
  ms.cubature.source = c.source;
  ms.cubature.weights = c.weights;
  ms.cubature.modes = ms.basis.modes();
  ms.cubature.tolerance = settings.tolerance;
  ms.cubature.training_residual = report.training_residual;
  ms.cubature.validation_residual = report.validation_residual;
  return report;
}

}  // namespace freeform::sim
