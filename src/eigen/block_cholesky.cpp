// Definitions behind eigen/block_cholesky.hpp: the right-looking block factorisation. Column k of
// the elimination factors its diagonal block, scales the blocks below it by that factor, and
// subtracts their products from the blocks of the later columns they meet (creating the fill
// blocks there).
#include "freeform/eigen/block_cholesky.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <set>
#include <string>

#include "freeform/core/error.hpp"

namespace freeform::eigen {

BlockSparseMatrix::BlockSparseMatrix(std::vector<std::vector<long>> indices) : indices_(std::move(indices)) {
  long n = 0;
  for (const auto& part : indices_) n += long(part.size());
  owner_.assign(size_t(n), {-1, -1});
  for (size_t p = 0; p < indices_.size(); ++p)
    for (size_t k = 0; k < indices_[p].size(); ++k) {
      const long i = indices_[p][k];
      require(i >= 0 && i < n && owner_[size_t(i)].first < 0,
              "block matrix: coordinate " + std::to_string(i) + " is out of range or in two parts");
      owner_[size_t(i)] = {long(p), long(k)};
    }
  diagonal_.resize(indices_.size());
  for (size_t p = 0; p < indices_.size(); ++p) diagonal_[p].setZero(long(indices_[p].size()), long(indices_[p].size()));
}

MatrixX& BlockSparseMatrix::make_dense(long n) {
  std::vector<long> all(static_cast<size_t>(n));
  for (long i = 0; i < n; ++i) all[size_t(i)] = i;
  *this = BlockSparseMatrix({std::move(all)});
  return diagonal_[0];
}

MatrixX& BlockSparseMatrix::coupling(long p, long q) {
  require(p >= 0 && p < q && q < parts(), "block matrix: coupling blocks are (p, q) with p < q");
  auto [it, added] = couplings_.try_emplace({p, q});
  if (added) it->second.setZero(long(indices_[size_t(p)].size()), long(indices_[size_t(q)].size()));
  return it->second;
}

void BlockSparseMatrix::fix(long i) {
  const auto [p, k] = owner_[size_t(i)];
  MatrixX& D = diagonal_[size_t(p)];
  D.row(k).setZero();
  D.col(k).setZero();
  D(k, k) = 1;
  for (auto& [pq, C] : couplings_) {
    if (pq.first == p) C.row(k).setZero();
    if (pq.second == p) C.col(k).setZero();
  }
}

void BlockSparseMatrix::shift_diagonal(double s) {
  for (MatrixX& D : diagonal_) D.diagonal().array() += s;
}

double BlockSparseMatrix::largest_diagonal() const {
  double out = 0;
  for (const MatrixX& D : diagonal_)
    if (D.size() > 0) out = std::max(out, D.diagonal().cwiseAbs().maxCoeff());
  return out;
}

MatrixX BlockSparseMatrix::to_dense() const {
  MatrixX A = MatrixX::Zero(size(), size());
  for (long p = 0; p < parts(); ++p) {
    const auto& I = indices(p);
    for (size_t r = 0; r < I.size(); ++r)
      for (size_t c = 0; c < I.size(); ++c) A(I[r], I[c]) = diagonal_[size_t(p)](long(r), long(c));
  }
  for (const auto& [pq, C] : couplings_) {
    const auto &I = indices(pq.first), &J = indices(pq.second);
    for (size_t r = 0; r < I.size(); ++r)
      for (size_t c = 0; c < J.size(); ++c) A(I[r], J[c]) = A(J[c], I[r]) = C(long(r), long(c));
  }
  return A;
}

std::vector<long> minimum_degree_order(long n, const std::vector<std::pair<long, long>>& edges) {
  std::vector<std::set<long>> neighbours(static_cast<size_t>(n));
  for (const auto& [p, q] : edges)
    if (p != q) {
      neighbours[size_t(p)].insert(q);
      neighbours[size_t(q)].insert(p);
    }
  std::vector<char> done(static_cast<size_t>(n), 0);
  std::vector<long> order;
  order.reserve(size_t(n));
  for (long step = 0; step < n; ++step) {
    long best = -1;
    for (long p = 0; p < n; ++p)
      if (!done[size_t(p)] && (best < 0 || neighbours[size_t(p)].size() < neighbours[size_t(best)].size())) best = p;
    done[size_t(best)] = 1;
    order.push_back(best);
    const std::set<long> around = std::move(neighbours[size_t(best)]);
    for (long u : around) {
      neighbours[size_t(u)].erase(best);
      for (long v : around)
        if (v != u) neighbours[size_t(u)].insert(v);
    }
  }
  return order;
}

bool BlockCholesky::compute(BlockSparseMatrix A) {
  const long n = A.parts();
  size_ = A.size();
  std::vector<std::pair<long, long>> edges;
  for (const auto& entry : A.couplings()) edges.push_back(entry.first);
  order_ = minimum_degree_order(n, edges);
  std::vector<long> position(static_cast<size_t>(n));
  for (long k = 0; k < n; ++k) position[size_t(order_[size_t(k)])] = k;
  indices_.resize(size_t(n));
  columns_.assign(size_t(n), Column{});
  for (long k = 0; k < n; ++k) {
    indices_[size_t(k)] = A.indices(order_[size_t(k)]);
    columns_[size_t(k)].L = std::move(A.diagonal(order_[size_t(k)]));
  }
  // block (i, j) of the permuted matrix below the diagonal (i > j): A's block of the parts
  // there, transposed when the row part comes first in A's numbering
  for (auto& [pq, C] : A.couplings_) {
    const long i = position[size_t(pq.first)], j = position[size_t(pq.second)];
    if (i > j) columns_[size_t(j)].below[i] = std::move(C);
    else columns_[size_t(i)].below[j] = C.transpose();
  }
  for (long k = 0; k < n; ++k) {
    Column& col = columns_[size_t(k)];
    // in place: the factor overwrites the lower triangle, which is all that is read after
    const Eigen::LLT<Eigen::Ref<MatrixX>> llt(col.L);
    if (llt.info() != Eigen::Success) return false;
    // L_ik = A_ik L_kk^-T
    for (auto& entry : col.below) col.L.triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(entry.second);
    // the Schur complement's update of the later columns: A_ij -= L_ik L_jk^T
    for (auto i = col.below.begin(); i != col.below.end(); ++i) {
      columns_[size_t(i->first)].L.selfadjointView<Eigen::Lower>().rankUpdate(i->second, -1.0);
      for (auto j = col.below.begin(); j != i; ++j) {
        auto [target, added] = columns_[size_t(j->first)].below.try_emplace(i->first);
        if (added) target->second.setZero(i->second.rows(), j->second.rows());
        target->second.noalias() -= i->second * j->second.transpose();
      }
    }
  }
  return true;
}

VectorX BlockCholesky::solve(const VectorX& b) const {
  require(b.size() == size_, "block Cholesky: right-hand side of the wrong size");
  const long n = long(columns_.size());
  // one part in order (a single object's dense Hessian): the two triangular solves in place, no
  // gathering (this is every Newton iteration of a simulator alone)
  if (n == 1) {
    const std::vector<long>& I = indices_[0];
    bool in_order = true;
    for (size_t r = 0; r < I.size() && in_order; ++r) in_order = I[r] == long(r);
    if (in_order) {
      VectorX x = b;
      columns_[0].L.triangularView<Eigen::Lower>().solveInPlace(x);
      columns_[0].L.triangularView<Eigen::Lower>().transpose().solveInPlace(x);
      return x;
    }
  }
  std::vector<VectorX> y(static_cast<size_t>(n));
  for (long k = 0; k < n; ++k) {
    const auto& I = indices_[size_t(k)];
    y[size_t(k)].resize(long(I.size()));
    for (size_t r = 0; r < I.size(); ++r) y[size_t(k)](long(r)) = b(I[r]);
  }
  for (long k = 0; k < n; ++k) {  // L y = b
    const Column& col = columns_[size_t(k)];
    col.L.triangularView<Eigen::Lower>().solveInPlace(y[size_t(k)]);
    for (const auto& [i, B] : col.below) y[size_t(i)].noalias() -= B * y[size_t(k)];
  }
  for (long k = n - 1; k >= 0; --k) {  // L^T x = y
    const Column& col = columns_[size_t(k)];
    for (const auto& [i, B] : col.below) y[size_t(k)].noalias() -= B.transpose() * y[size_t(i)];
    col.L.triangularView<Eigen::Lower>().transpose().solveInPlace(y[size_t(k)]);
  }
  VectorX x(size_);
  for (long k = 0; k < n; ++k) {
    const auto& I = indices_[size_t(k)];
    for (size_t r = 0; r < I.size(); ++r) x(I[r]) = y[size_t(k)](long(r));
  }
  return x;
}

long BlockCholesky::off_diagonal_blocks() const {
  long out = 0;
  for (const Column& c : columns_) out += long(c.below.size());
  return out;
}

}  // namespace freeform::eigen
