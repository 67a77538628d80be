#pragma once
// A symmetric matrix of dense blocks over a graph of parts, and its Cholesky factorisation by
// blocks. The Hessian of several objects solved together (sim/world.hpp) has this shape: each
// object's own block is dense (its handles couple through every cubature point), and two
// objects' coupling block is nonzero only while they touch. Factoring it as one dense matrix
// costs (sum of the parts)^3; by blocks, in minimum-degree order of the coupling graph, parts
// that touch nothing cost their own block's factorisation alone, and a row of objects each
// touching its neighbours costs a few block products per object (the minimum-degree ordering:
// George and Liu, SIAM Review 31, 1989).
//
// Hand-written, not CHOLMOD: at these sizes (tens of parts of 100-800 coordinates) CHOLMOD's
// supernodal factorisation spent 40% of a ten-object step in its BLAS threads' yields, and its
// simplicial one was slower than a dense factorisation (docs/benchmarks.md, "Objects in
// contact"). Every block operation here is Eigen's dense LLT, triangular solve or product.
#include <map>
#include <utility>
#include <vector>

#include "freeform/core/types.hpp"

namespace freeform::eigen {

/// A symmetric n x n matrix as dense blocks: part p owns the coordinates indices(p) of the whole
/// vector (row k of its blocks is coordinate indices(p)[k]); its diagonal block is dense, and the
/// block of two parts p < q (rows of p, columns of q; its transpose is block (q, p)) is stored
/// only where it was asked for.
class BlockSparseMatrix {
public:
  BlockSparseMatrix() = default;
  /// Parts owning the given coordinates: every coordinate 0 .. n-1 exactly once over all parts
  /// (throws otherwise). Blocks zero, no couplings.
  explicit BlockSparseMatrix(std::vector<std::vector<long>> indices);
  /// One part owning coordinates 0 .. n-1 in order (a dense matrix); returns its block, n x n zero.
  MatrixX& make_dense(long n);

  long parts() const { return long(indices_.size()); }
  long size() const { return long(owner_.size()); }
  const std::vector<long>& indices(long p) const { return indices_[size_t(p)]; }
  MatrixX& diagonal(long p) { return diagonal_[size_t(p)]; }
  const MatrixX& diagonal(long p) const { return diagonal_[size_t(p)]; }
  /// Block (p, q) for p < q, zero when first asked for.
  MatrixX& coupling(long p, long q);
  const std::map<std::pair<long, long>, MatrixX>& couplings() const { return couplings_; }

  /// Coordinate i decoupled from every other, with a unit diagonal (a held coordinate).
  void fix(long i);
  /// Adds s to every diagonal entry.
  void shift_diagonal(double s);
  /// The largest |A_ii|.
  double largest_diagonal() const;
  /// The whole matrix (tests, small cases).
  MatrixX to_dense() const;

private:
  friend class BlockCholesky;  // takes the blocks over
  std::vector<std::vector<long>> indices_;
  std::vector<std::pair<long, long>> owner_;  // per coordinate: its part and its row in the part's blocks
  std::vector<MatrixX> diagonal_;
  std::map<std::pair<long, long>, MatrixX> couplings_;
};

/// The parts of a graph (n parts, the undirected `edges`) in minimum-degree elimination order:
/// each time the part with the fewest remaining neighbours (the lowest index among equals),
/// whose neighbours then become neighbours of each other (the fill). Deterministic.
std::vector<long> minimum_degree_order(long n, const std::vector<std::pair<long, long>>& edges);

/// L L^T = A by blocks, the parts eliminated in minimum_degree_order of A's couplings.
class BlockCholesky {
public:
  /// False when A is not positive definite (a diagonal block of the elimination has no
  /// Cholesky factor). A's blocks are taken over (move it in when it is not needed after).
  bool compute(BlockSparseMatrix A);
  /// x with A x = b (b of A's size).
  VectorX solve(const VectorX& b) const;
  /// Blocks below the diagonal in L: A's couplings plus the fill.
  long off_diagonal_blocks() const;

private:
  struct Column {
    MatrixX L;                      // the diagonal block's lower Cholesky factor
    std::map<long, MatrixX> below;  // by the row part's elimination position
  };
  std::vector<long> order_;                 // elimination position -> part
  std::vector<std::vector<long>> indices_;  // per elimination position: the part's coordinates
  std::vector<Column> columns_;
  long size_ = 0;
};

}  // namespace freeform::eigen
