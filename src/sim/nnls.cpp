// Definitions behind sim/nnls.hpp (Lawson and Hanson 1974; An, Kim and James 2008).
#include "freeform/sim/nnls.hpp"

#include <Eigen/Cholesky>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace freeform::sim {

int nnls_gram(const Eigen::MatrixXd& G, const Eigen::VectorXd& h, Eigen::VectorXd& x, int max_iterations) {
  const long n = h.size();
  if (max_iterations < 0) max_iterations = int(3 * n + 10);
  const double scale = std::max(G.diagonal().maxCoeff(), 1e-300);
  const double grad_tol = 1e-12 * std::max(h.cwiseAbs().maxCoeff(), 1e-300);
  std::vector<char> passive(size_t(n), 0);
  for (long i = 0; i < n; ++i) passive[size_t(i)] = x(i) > 0;
  // solves the unconstrained problem on the passive set, zeros elsewhere
  auto solve_passive = [&](Eigen::VectorXd& s) {
    std::vector<long> idx;
    for (long i = 0; i < n; ++i)
      if (passive[size_t(i)]) idx.push_back(i);
    const long k = long(idx.size());
    Eigen::MatrixXd Gp(k, k);
    Eigen::VectorXd hp(k);
    for (long a = 0; a < k; ++a) {
      hp(a) = h(idx[size_t(a)]);
      for (long c = 0; c < k; ++c) Gp(a, c) = G(idx[size_t(a)], idx[size_t(c)]);
    }
    // a whisper of regularisation: candidate points close together give nearly parallel columns
    Gp.diagonal().array() += 1e-13 * scale;
    const Eigen::VectorXd sp = Gp.ldlt().solve(hp);
    s.setZero(n);
    for (long a = 0; a < k; ++a) s(idx[size_t(a)]) = sp(a);
  };
  int outer = 0;
  Eigen::VectorXd s;
  for (; outer < max_iterations; ++outer) {
    const Eigen::VectorXd grad = h - G * x;  // minus half the gradient
    long best = -1;
    double best_value = grad_tol;
    for (long i = 0; i < n; ++i)
      if (!passive[size_t(i)] && grad(i) > best_value) { best_value = grad(i); best = i; }
    if (best < 0) break;  // KKT conditions hold
    passive[size_t(best)] = 1;
    for (int inner = 0; inner < 3 * n + 10; ++inner) {
      solve_passive(s);
      double alpha = 1.0;
      bool feasible = true;
      for (long i = 0; i < n; ++i)
        if (passive[size_t(i)] && s(i) <= 0) {
          feasible = false;
          alpha = std::min(alpha, x(i) / std::max(x(i) - s(i), 1e-300));
        }
      if (feasible) { x = s; break; }
      x += alpha * (s - x);
      for (long i = 0; i < n; ++i)
        if (passive[size_t(i)] && x(i) <= 1e-15 * std::max(1.0, x.cwiseAbs().maxCoeff())) { passive[size_t(i)] = 0; x(i) = 0; }
    }
  }
  return outer;
}

GreedyNnlsResult greedy_nnls(const Eigen::MatrixXf& A, const Eigen::VectorXd& b, double tolerance, long max_columns) {
  GreedyNnlsResult out;
  const long C = A.cols();
  const double bnorm = b.norm();
  if (C == 0 || bnorm == 0) { out.relative_residual = bnorm == 0 ? 0 : 1; return out; }
  const Eigen::VectorXd column_norm = A.colwise().norm().transpose().cast<double>();
  Eigen::VectorXf rf;
  std::vector<char> taken(size_t(C), 0);
  std::vector<long> sel;
  Eigen::MatrixXd G(0, 0);
  Eigen::VectorXd h(0), x(0);
  Eigen::VectorXd r = b;
  const double bb = b.squaredNorm();
  Eigen::VectorXd corr(C);
  while (long(sel.size()) < std::min(max_columns, C)) {
    // alignment of every candidate with the residual (normalised columns), in parallel
    rf = r.cast<float>();
    tbb::parallel_for(tbb::blocked_range<long>(0, C, 256), [&](const tbb::blocked_range<long>& rg) {
      for (long c = rg.begin(); c < rg.end(); ++c)
        corr(c) = taken[size_t(c)] || column_norm(c) == 0 ? -1.0 : double(A.col(c).dot(rf)) / column_norm(c);
    });
    // a batch of the best-aligned candidates per round (1 + |S| / 16, so the rounds grow
    // geometrically): each round streams all of A once, which is the cost of the fit
    const long batch = std::min(1 + long(sel.size()) / 16, std::min(max_columns, C) - long(sel.size()));
    std::vector<long> best;
    {
      std::vector<long> ids(static_cast<size_t>(C));
      for (long c = 0; c < C; ++c) ids[size_t(c)] = c;
      std::partial_sort(ids.begin(), ids.begin() + batch, ids.end(), [&](long a, long b2) { return corr(a) > corr(b2); });
      for (long i = 0; i < batch; ++i)
        if (corr(ids[size_t(i)]) > 0) best.push_back(ids[size_t(i)]);
    }
    if (best.empty()) break;  // no column reduces the residual with a positive weight
    for (long c : best) {
      taken[size_t(c)] = 1;
      // grow the Gram system by the new column
      const long k = long(sel.size());
      Eigen::VectorXd g(k + 1);
      const Eigen::VectorXd ac = A.col(c).cast<double>();
      for (long i = 0; i < k; ++i) g(i) = A.col(sel[size_t(i)]).cast<double>().dot(ac);
      g(k) = ac.squaredNorm();
      sel.push_back(c);
      G.conservativeResize(k + 1, k + 1);
      G.row(k) = g.transpose();
      G.col(k) = g;
      h.conservativeResize(k + 1);
      h(k) = ac.dot(b);
      x.conservativeResize(k + 1);
      x(k) = 0;
    }
    const long k = long(sel.size()) - 1;
    nnls_gram(G, h, x);
    // drop columns whose weight went to zero (they stay taken: An et al. do not revisit them)
    std::vector<long> keep;
    for (long i = 0; i <= k; ++i)
      if (x(i) > 0) keep.push_back(i);
    if (long(keep.size()) <= k) {
      Eigen::MatrixXd G2(long(keep.size()), long(keep.size()));
      Eigen::VectorXd h2(long(keep.size())), x2(long(keep.size()));
      std::vector<long> sel2;
      for (size_t a = 0; a < keep.size(); ++a) {
        h2(long(a)) = h(keep[a]);
        x2(long(a)) = x(keep[a]);
        sel2.push_back(sel[size_t(keep[a])]);
        for (size_t c = 0; c < keep.size(); ++c) G2(long(a), long(c)) = G(keep[a], keep[c]);
      }
      G = G2; h = h2; x = x2; sel = sel2;
    }
    r = b;
    for (size_t i = 0; i < sel.size(); ++i) r.noalias() -= x(long(i)) * A.col(sel[i]).cast<double>();
    out.relative_residual = std::sqrt(std::max(0.0, r.squaredNorm() / bb));
    out.residual_history.push_back(out.relative_residual);
    if (out.relative_residual <= tolerance) break;
  }
  out.columns = sel;
  out.weights = x;
  return out;
}

}  // namespace freeform::sim
