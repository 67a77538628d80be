// Definitions behind sim/nnls.hpp (Lawson and Hanson 1974, ch. 23; An, Kim and James 2008).
//
// Both solvers run Lawson and Hanson's active-set loop on a Cholesky factor of the passive
// columns' Gram matrix that is updated, not recomputed: a column joining the passive set costs
// one forward substitution, one leaving costs a rank-one update of the trailing block, each
// O(p^2) for p passive columns. A fresh factorisation per inner iteration made the greedy fit
// O(k^4) in its k selected points (19.5 s of the beam's m = 32 build; docs/benchmarks.md).
#include "freeform/sim/nnls.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace freeform::sim {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

/// L L^T = G_PP + reg I over the passive columns P (kept in the order they joined), and
/// y = L^-1 h_P, so that the passive least-squares solution is L^-T y.
class PassiveFactor {
public:
  explicit PassiveFactor(double reg) : reg_(reg) {}

  long size() const { return long(members_.size()); }
  const std::vector<long>& members() const { return members_; }

  /// Appends column j: `g` holds G(members, j), `gjj` = G(j, j), `hj` = h(j).
  void add(long j, const VectorXd& g, double gjj, double hj) {
    const long p = size();
    reserve(p + 1);
    auto L = L_.topLeftCorner(p, p).triangularView<Eigen::Lower>();
    VectorXd l = g;
    L.solveInPlace(l);
    // the regularisation keeps d > 0 for candidates close together (nearly parallel columns)
    const double d = std::sqrt(std::max(gjj + reg_ - l.squaredNorm(), reg_));
    L_.row(p).head(p) = l.transpose();
    L_(p, p) = d;
    L_.col(p).head(p).setZero();
    y_.conservativeResize(p + 1);
    y_(p) = (hj - l.dot(y_.head(p))) / d;
    members_.push_back(j);
  }

  /// Appends the columns `js` at once: `G12` holds G(members, js), `G22` = G(js, js), `h2` =
  /// h(js). One triangular solve with nb right-hand sides and an nb x nb Cholesky instead of nb
  /// forward substitutions. Returns false (nothing changed) when the Schur complement is not
  /// numerically positive definite; the caller then appends one at a time.
  bool add_block(const std::vector<long>& js, const MatrixXd& G12, MatrixXd G22, const VectorXd& h2) {
    const long p = size(), nb = long(js.size());
    reserve(p + nb);
    MatrixXd L21t = G12;  // p x nb: L11^-1 G12 = L21^T
    L_.topLeftCorner(p, p).triangularView<Eigen::Lower>().solveInPlace(L21t);
    G22.diagonal().array() += reg_;
    G22.noalias() -= L21t.transpose() * L21t;
    const Eigen::LLT<MatrixXd> llt(G22);
    if (llt.info() != Eigen::Success || llt.matrixLLT().diagonal().minCoeff() <= std::sqrt(reg_)) return false;
    L_.block(p, 0, nb, p) = L21t.transpose();
    L_.block(p, p, nb, nb) = llt.matrixL();
    L_.block(0, p, p, nb).setZero();
    y_.conservativeResize(p + nb);
    VectorXd y2 = h2 - L21t.transpose() * y_.head(p);
    L_.block(p, p, nb, nb).triangularView<Eigen::Lower>().solveInPlace(y2);
    y_.tail(nb) = y2;
    members_.insert(members_.end(), js.begin(), js.end());
    return true;
  }

  /// Removes the member at position `pos`: the trailing block L33 becomes the factor of
  /// L33 L33^T + l32 l32^T (Givens-style rank-one update), and y's trailing part is re-solved.
  void remove_at(long pos, const VectorXd& h_of_members_after) {
    const long p = size(), q = p - pos - 1;
    VectorXd v = L_.col(pos).segment(pos + 1, q);
    // shift the rows and columns after pos up and left by one (column by column: contiguous)
    for (long c = 0; c < pos; ++c) {
      auto col = L_.col(c);
      std::copy(col.data() + pos + 1, col.data() + p, col.data() + pos);
    }
    for (long c = pos; c < p - 1; ++c) L_.col(c).segment(pos, q) = L_.col(c + 1).segment(pos + 1, q);
    auto T = L_.block(pos, pos, q, q);
    for (long k = 0; k < q; ++k) {
      const double lkk = T(k, k), r = std::hypot(lkk, v(k));
      const double c = r / lkk, s = v(k) / lkk;
      T(k, k) = r;
      const long rest = q - k - 1;
      if (rest > 0) {
        T.col(k).tail(rest) = (T.col(k).tail(rest) + s * v.tail(rest)) / c;
        v.tail(rest) = c * v.tail(rest) - s * T.col(k).tail(rest);
      }
    }
    for (long r = 0; r < p; ++r) L_(r, p - 1) = 0;
    L_.row(p - 1).head(p).setZero();
    members_.erase(members_.begin() + pos);
    // y_head stays; y_tail = L33^-1 (h_3 - L31 y_1)
    VectorXd tail = h_of_members_after - L_.block(pos, 0, q, pos) * y_.head(pos);
    L_.block(pos, pos, q, q).triangularView<Eigen::Lower>().solveInPlace(tail);
    y_.conservativeResize(p - 1);
    y_.tail(q) = tail;
  }

  /// The passive least-squares solution, in the order of members().
  VectorXd solution() const {
    const long p = size();
    VectorXd s = y_;
    L_.topLeftCorner(p, p).triangularView<Eigen::Lower>().transpose().solveInPlace(s);
    return s;
  }

  /// Renumbers the members (column indices) after the caller compacts its columns.
  void renumber(const std::vector<long>& new_index) {
    for (long& j : members_) j = new_index[size_t(j)];
  }

private:
  void reserve(long p) {
    if (L_.rows() >= p) return;
    const long cap = std::max<long>(2 * L_.rows(), std::max<long>(p, 16));
    MatrixXd grown = MatrixXd::Zero(cap, cap);
    grown.topLeftCorner(L_.rows(), L_.cols()) = L_;
    L_.swap(grown);
  }

  double reg_;
  MatrixXd L_;  // capacity x capacity; the leading size() x size() block is the factor
  VectorXd y_;
  std::vector<long> members_;
};

/// Lawson-Hanson on min x^T G x - 2 h^T x, x >= 0, from the feasible x whose positive entries
/// are exactly the factor's members. Returns the number of outer iterations.
int lawson_hanson(const MatrixXd& G, const VectorXd& h, VectorXd& x, PassiveFactor& factor, double grad_tol,
                  int max_iterations) {
  const long n = h.size();
  std::vector<char> passive(size_t(n), 0);
  for (long j : factor.members()) passive[size_t(j)] = 1;
  auto gradient_at = [&](long j) {  // minus half the gradient, h_j - G_j x, over the passive x
    double g = h(j);
    for (long i : factor.members()) g -= G(i, j) * x(i);  // G symmetric: down column j, not along a row
    return g;
  };
  auto add = [&](long j) {
    const auto& mem = factor.members();
    VectorXd g(long(mem.size()));
    for (size_t a = 0; a < mem.size(); ++a) g(long(a)) = G(mem[a], j);
    factor.add(j, g, G(j, j), h(j));
    passive[size_t(j)] = 1;
  };
  auto remove = [&](long pos) {
    const auto& mem = factor.members();
    VectorXd h_after(long(mem.size()) - pos - 1);
    for (long a = pos + 1; a < long(mem.size()); ++a) h_after(a - pos - 1) = h(mem[size_t(a)]);
    passive[size_t(mem[size_t(pos)])] = 0;
    x(mem[size_t(pos)]) = 0;
    factor.remove_at(pos, h_after);
  };
  // the passive least-squares solution, stepping back to feasibility: members that reach zero
  // on the way from x to it leave (Lawson and Hanson's inner loop; a member at zero whose
  // solution entry is positive stays, which is what lets several columns join at once)
  auto solve_passive = [&] {
    for (int inner = 0; inner < 3 * n + 10; ++inner) {
      const VectorXd s = factor.solution();
      const auto& mem = factor.members();
      double alpha = 1.0;
      long blocking = -1;  // the member that reaches zero first along x -> s
      for (size_t a = 0; a < mem.size(); ++a)
        if (s(long(a)) <= 0) {
          const double xi = x(mem[a]), t = xi / std::max(xi - s(long(a)), 1e-300);
          if (blocking < 0 || t < alpha) { alpha = std::min(alpha, t); blocking = long(a); }
        }
      if (blocking < 0) {
        for (size_t a = 0; a < mem.size(); ++a) x(mem[a]) = s(long(a));
        return;
      }
      double xmax = 1.0;
      for (size_t a = 0; a < mem.size(); ++a) {
        x(mem[a]) += alpha * (s(long(a)) - x(mem[a]));
        xmax = std::max(xmax, std::abs(x(mem[a])));
      }
      x(mem[size_t(blocking)]) = 0;
      for (long a = factor.size() - 1; a >= 0; --a)
        if (x(factor.members()[size_t(a)]) <= 1e-15 * xmax && s(a) <= x(factor.members()[size_t(a)])) remove(a);
    }
  };
  // every column whose gradient points inward joins at once (a greedy round's batch: one blocked
  // factor update and one solve instead of one of each per column); the NNLS optimum is unique
  // (G + reg I is positive definite), so the loop below ends where one-at-a-time joins would
  {
    std::vector<long> violating;
    for (long j = 0; j < n; ++j)
      if (!passive[size_t(j)] && gradient_at(j) > grad_tol) violating.push_back(j);
    if (violating.size() > 1) {
      const auto& mem = factor.members();
      const long p = long(mem.size()), nb = long(violating.size());
      MatrixXd G12(p, nb), G22(nb, nb);
      VectorXd h2(nb);
      for (long c = 0; c < nb; ++c) {
        const long j = violating[size_t(c)];
        for (long a = 0; a < p; ++a) G12(a, c) = G(mem[size_t(a)], j);
        for (long r = 0; r < nb; ++r) G22(r, c) = G(violating[size_t(r)], j);
        h2(c) = h(j);
      }
      if (factor.add_block(violating, G12, G22, h2)) {
        for (long j : violating) passive[size_t(j)] = 1;
        solve_passive();
      }
    }
  }
  int outer = 0;
  for (; outer < max_iterations; ++outer) {
    long best = -1;
    double best_value = grad_tol;
    for (long j = 0; j < n; ++j)
      if (!passive[size_t(j)]) {
        const double g = gradient_at(j);
        if (g > best_value) { best_value = g; best = j; }
      }
    if (best < 0) break;  // KKT conditions hold
    add(best);
    solve_passive();
  }
  return outer;
}

}  // namespace

int nnls_gram(const Eigen::MatrixXd& G, const Eigen::VectorXd& h, Eigen::VectorXd& x, int max_iterations) {
  const long n = h.size();
  if (max_iterations < 0) max_iterations = int(3 * n + 10);
  const double scale = std::max(n > 0 ? G.diagonal().maxCoeff() : 0.0, 1e-300);
  const double grad_tol = 1e-12 * std::max(n > 0 ? h.cwiseAbs().maxCoeff() : 0.0, 1e-300);
  PassiveFactor factor(1e-13 * scale);
  // the warm start's positive entries join one at a time (their order does not change the solution)
  VectorXd start = x;
  x.setZero();
  for (long j = 0; j < n; ++j)
    if (start(j) > 0) {
      VectorXd g(factor.size());
      for (long a = 0; a < factor.size(); ++a) g(a) = G(factor.members()[size_t(a)], j);
      factor.add(j, g, G(j, j), h(j));
      x(j) = start(j);
    }
  return lawson_hanson(G, h, x, factor, grad_tol, max_iterations);
}

struct GreedyNnls::State {
  const Eigen::MatrixXf& A;
  Eigen::VectorXd b;
  double bb = 0;
  Eigen::VectorXd column_norm;
  std::vector<char> taken;
  std::vector<long> sel;  // selected columns of A
  Eigen::MatrixXd As;     // those columns in double (rows x capacity; the first |sel| are used)
  Eigen::MatrixXd G;      // their Gram matrix
  Eigen::VectorXd h, x;   // As^T b and the weights
  PassiveFactor factor;
  Eigen::VectorXd r;      // b - As x
  GreedyNnlsResult result;
  bool exhausted = false;  // no candidate reduces the residual any more

  State(const Eigen::MatrixXf& A_, const Eigen::VectorXd& b_, double reg) : A(A_), b(b_), factor(reg) {}
};

GreedyNnls::GreedyNnls(const Eigen::MatrixXf& A, const Eigen::VectorXd& b) {
  // the regularisation is relative to the largest column's squared norm, fixed for the whole fit
  const Eigen::VectorXd norms = A.colwise().norm().transpose().cast<double>();
  const double scale = std::max(norms.size() > 0 ? norms.maxCoeff() * norms.maxCoeff() : 0.0, 1e-300);
  s_ = std::make_unique<State>(A, b, 1e-13 * scale);
  s_->column_norm = norms;
  s_->bb = b.squaredNorm();
  s_->taken.assign(size_t(A.cols()), 0);
  s_->r = b;
  s_->result.relative_residual = s_->bb == 0 ? 0 : 1;
}

GreedyNnls::~GreedyNnls() = default;

const GreedyNnlsResult& GreedyNnls::fit(double tolerance, long max_columns) {
  State& s = *s_;
  const Eigen::MatrixXf& A = s.A;
  const long C = A.cols(), R = A.rows();
  GreedyNnlsResult& out = s.result;
  if (C == 0 || s.bb == 0) return out;
  Eigen::VectorXd corr(C);
  while (!s.exhausted && out.relative_residual > tolerance && long(s.sel.size()) < std::min(max_columns, C)) {
    // alignment of every candidate with the residual (normalised columns), in parallel
    const Eigen::VectorXf rf = s.r.cast<float>();
    tbb::parallel_for(tbb::blocked_range<long>(0, C, 256), [&](const tbb::blocked_range<long>& rg) {
      for (long c = rg.begin(); c < rg.end(); ++c)
        corr(c) = s.taken[size_t(c)] || s.column_norm(c) == 0 ? -1.0 : double(A.col(c).dot(rf)) / s.column_norm(c);
    });
    // a batch of the best-aligned candidates per round (1 + |S| / 16, so the rounds grow
    // geometrically): each round streams all of A once
    const long batch = std::min(1 + long(s.sel.size()) / 16, std::min(max_columns, C) - long(s.sel.size()));
    std::vector<long> best;
    {
      std::vector<long> ids(static_cast<size_t>(C));
      std::iota(ids.begin(), ids.end(), 0L);
      std::partial_sort(ids.begin(), ids.begin() + batch, ids.end(), [&](long a, long b2) { return corr(a) > corr(b2); });
      for (long i = 0; i < batch; ++i)
        if (corr(ids[size_t(i)]) > 0) best.push_back(ids[size_t(i)]);
    }
    if (best.empty()) {  // no column reduces the residual with a positive weight
      s.exhausted = true;
      break;
    }
    // grow the Gram system by the batch: one product of the batch against the selected columns
    const long k0 = long(s.sel.size()), nb = long(best.size()), k = k0 + nb;
    if (s.As.cols() < k) {
      Eigen::MatrixXd grown(R, std::max<long>(2 * s.As.cols(), std::max<long>(k, 64)));
      if (k0 > 0) grown.leftCols(k0) = s.As.leftCols(k0);
      s.As.swap(grown);
    }
    for (long i = 0; i < nb; ++i) s.As.col(k0 + i) = A.col(best[size_t(i)]).cast<double>();
    const auto Ab = s.As.middleCols(k0, nb);
    Eigen::MatrixXd G(k, k);
    G.topLeftCorner(k0, k0) = s.G;
    // the k x nb product in row blocks in parallel (Eigen's own products run on one thread)
    tbb::parallel_for(tbb::blocked_range<long>(0, k, 128), [&](const tbb::blocked_range<long>& rows) {
      G.block(rows.begin(), k0, rows.size(), nb).noalias() = s.As.middleCols(rows.begin(), rows.size()).transpose() * Ab;
    });
    G.bottomLeftCorner(nb, k0) = G.topRightCorner(k0, nb).transpose();
    s.G.swap(G);
    s.h.conservativeResize(k);
    s.h.tail(nb).noalias() = Ab.transpose() * s.b;
    s.x.conservativeResize(k);
    s.x.tail(nb).setZero();
    for (long c : best) {
      s.taken[size_t(c)] = 1;
      s.sel.push_back(c);
    }
    lawson_hanson(s.G, s.h, s.x, s.factor, 1e-12 * s.h.cwiseAbs().maxCoeff(), int(3 * k + 10));
    // drop columns whose weight went to zero (they stay taken: An et al. do not revisit them)
    std::vector<long> keep, new_index(size_t(k), -1);
    for (long i = 0; i < k; ++i)
      if (s.x(i) > 0) {
        new_index[size_t(i)] = long(keep.size());
        keep.push_back(i);
      }
    if (long(keep.size()) < k) {
      const long kk = long(keep.size());
      Eigen::MatrixXd G2(kk, kk);
      Eigen::VectorXd h2(kk), x2(kk);
      std::vector<long> sel2;
      for (long a = 0; a < kk; ++a) {
        const long i = keep[size_t(a)];
        h2(a) = s.h(i);
        x2(a) = s.x(i);
        sel2.push_back(s.sel[size_t(i)]);
        if (i != a) s.As.col(a) = s.As.col(i);  // i >= a: compaction in place
      }
      for (long c = 0; c < kk; ++c) {  // down the columns (G is column-major)
        const double* from = s.G.col(keep[size_t(c)]).data();
        double* to = G2.col(c).data();
        for (long a = 0; a < kk; ++a) to[a] = from[keep[size_t(a)]];
      }
      s.G.swap(G2);
      s.h.swap(h2);
      s.x.swap(x2);
      s.sel.swap(sel2);
      s.factor.renumber(new_index);
    }
    s.r = s.b;
    s.r.noalias() -= s.As.leftCols(long(s.sel.size())) * s.x;
    out.relative_residual = std::sqrt(std::max(0.0, s.r.squaredNorm() / s.bb));
    out.residual_history.push_back(out.relative_residual);
  }
  out.columns = s.sel;
  out.weights = s.x;
  return out;
}

GreedyNnlsResult greedy_nnls(const Eigen::MatrixXf& A, const Eigen::VectorXd& b, double tolerance, long max_columns) {
  GreedyNnls fit(A, b);
  return fit.fit(tolerance, max_columns);
}

}  // namespace freeform::sim
