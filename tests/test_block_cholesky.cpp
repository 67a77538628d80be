// The block Cholesky factorisation (eigen/block_cholesky.hpp) against Eigen's dense LLT of the
// same matrix: random symmetric positive definite matrices on coupling graphs of every shape a
// world of objects makes (parts alone, a row, a star, all coupled, a random graph), parts of
// different sizes whose coordinates interleave in the whole vector as a world's do.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <numeric>
#include <random>

#include "freeform/core/error.hpp"
#include "freeform/eigen/block_cholesky.hpp"

using namespace freeform;
using eigen::BlockCholesky;
using eigen::BlockSparseMatrix;

namespace {

/// Parts of the given sizes whose coordinates are laid out as a world lays out its objects'
/// handles: three rows, each part's columns side by side in each row.
std::vector<std::vector<long>> interleaved(const std::vector<long>& columns) {
  const long total = std::accumulate(columns.begin(), columns.end(), 0L);
  std::vector<std::vector<long>> out;
  long offset = 0;
  for (long c : columns) {
    std::vector<long> part;
    for (long r = 0; r < 3; ++r)
      for (long k = 0; k < c; ++k) part.push_back(r * total + offset + k);
    out.push_back(part);
    offset += c;
  }
  return out;
}

/// A random symmetric positive definite matrix with the couplings `edges`: each part's block a
/// random Gram matrix plus a diagonal that dominates its couplings.
BlockSparseMatrix random_spd(const std::vector<long>& columns, const std::vector<std::pair<long, long>>& edges, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> n(0, 1);
  BlockSparseMatrix A(interleaved(columns));
  std::vector<double> row_sum(columns.size(), 0);
  for (const auto& [p, q] : edges) {
    MatrixX& C = A.coupling(p, q);
    for (long k = 0; k < C.size(); ++k) C.data()[k] = n(gen);
    row_sum[size_t(p)] += C.cwiseAbs().rowwise().sum().maxCoeff();
    row_sum[size_t(q)] += C.cwiseAbs().colwise().sum().maxCoeff();
  }
  for (long p = 0; p < A.parts(); ++p) {
    const long s = long(A.indices(p).size());
    MatrixX G(s, s);
    for (long k = 0; k < G.size(); ++k) G.data()[k] = n(gen);
    A.diagonal(p) = G * G.transpose() / double(s);
    A.diagonal(p).diagonal().array() += row_sum[size_t(p)] + 1;
  }
  return A;
}

/// Largest difference of the block solve from the dense one, relative to the solution's size.
double solve_error(const BlockSparseMatrix& A, unsigned seed) {
  BlockCholesky factor;
  EXPECT_TRUE(factor.compute(A));
  std::mt19937 gen(seed);
  std::normal_distribution<double> n(0, 1);
  VectorX b(A.size());
  for (long k = 0; k < b.size(); ++k) b(k) = n(gen);
  const MatrixX dense = A.to_dense();
  const VectorX expected = Eigen::LLT<MatrixX>(dense).solve(b);
  return (factor.solve(b) - expected).cwiseAbs().maxCoeff() / expected.cwiseAbs().maxCoeff();
}

}  // namespace

TEST(BlockCholesky, SolvesAsTheDenseFactorisationOnEveryCouplingShape) {
  const std::vector<long> sizes = {7, 4, 9, 5, 6, 8, 3};
  const long n = long(sizes.size());
  std::vector<std::pair<long, long>> none, row, star, all, random;
  for (long p = 0; p + 1 < n; ++p) row.push_back({p, p + 1});
  for (long p = 1; p < n; ++p) star.push_back({0, p});
  for (long p = 0; p < n; ++p)
    for (long q = p + 1; q < n; ++q) all.push_back({p, q});
  std::mt19937 gen(11);
  for (const auto& e : all)
    if (std::uniform_real_distribution<double>(0, 1)(gen) < 0.35) random.push_back(e);
  unsigned seed = 1;
  for (const auto* edges : {&none, &row, &star, &all, &random}) {
    const BlockSparseMatrix A = random_spd(sizes, *edges, seed);
    EXPECT_LT(solve_error(A, seed + 100), 1e-12) << edges->size() << " couplings";
    ++seed;
  }
  // one part: the dense factorisation itself
  BlockSparseMatrix one;
  MatrixX& D = one.make_dense(20);
  const MatrixX G = MatrixX::Random(20, 20);
  D = G * G.transpose() + MatrixX::Identity(20, 20);
  EXPECT_LT(solve_error(one, 5), 1e-12);
}

TEST(BlockCholesky, ARowOfPartsFillsNothingAndAStarIsOrderedFromItsLeaves) {
  // minimum degree eliminates a row from its ends and a star from a leaf, not its centre: no
  // block beyond the couplings themselves (a star's centre first would couple every leaf)
  const std::vector<long> sizes(6, 4);
  std::vector<std::pair<long, long>> row, star;
  for (long p = 0; p + 1 < 6; ++p) row.push_back({p, p + 1});
  for (long p = 1; p < 6; ++p) star.push_back({0, p});
  BlockCholesky f;
  ASSERT_TRUE(f.compute(random_spd(sizes, row, 3)));
  EXPECT_EQ(f.off_diagonal_blocks(), 5);
  ASSERT_TRUE(f.compute(random_spd(sizes, star, 4)));
  EXPECT_EQ(f.off_diagonal_blocks(), 5);
  EXPECT_NE(eigen::minimum_degree_order(6, star).front(), 0);
  // a cycle of four must fill one block, wherever it starts
  ASSERT_TRUE(f.compute(random_spd(std::vector<long>(4, 3), {{0, 1}, {1, 2}, {2, 3}, {0, 3}}, 5)));
  EXPECT_EQ(f.off_diagonal_blocks(), 5);
}

TEST(BlockCholesky, ReportsAMatrixThatIsNotPositiveDefinite) {
  // positive definite blocks whose coupling is too strong: the Schur complement of the second
  // part is indefinite, which only the factorisation by blocks can see
  BlockSparseMatrix A(interleaved({1, 1}));
  A.diagonal(0).setIdentity(3, 3);
  A.diagonal(1).setIdentity(3, 3);
  A.coupling(0, 1) = 1.5 * MatrixX::Identity(3, 3);
  BlockCholesky f;
  EXPECT_FALSE(f.compute(A));
  A.coupling(0, 1) = 0.5 * MatrixX::Identity(3, 3);
  EXPECT_TRUE(f.compute(A));
}

TEST(BlockCholesky, AFixedCoordinateIsDecoupledWithAUnitDiagonal) {
  BlockSparseMatrix A = random_spd({3, 4, 2}, {{0, 1}, {1, 2}}, 9);
  MatrixX expected = A.to_dense();
  for (long i : {2L, 10L, 25L}) {
    A.fix(i);
    expected.row(i).setZero();
    expected.col(i).setZero();
    expected(i, i) = 1;
  }
  EXPECT_EQ((A.to_dense() - expected).cwiseAbs().maxCoeff(), 0);
  EXPECT_LT(solve_error(A, 10), 1e-12);
}

TEST(BlockCholesky, RefusesPartsThatDoNotCoverTheCoordinatesOnce) {
  EXPECT_THROW(BlockSparseMatrix({{0, 1}, {1, 2}}), Error);
  EXPECT_THROW(BlockSparseMatrix({{0, 3}}), Error);
  BlockSparseMatrix A(interleaved({1, 1}));
  EXPECT_THROW(A.coupling(1, 0), Error);
}
