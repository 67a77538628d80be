// Counting spurious zero-energy modes (modes/spurious_modes.hpp).
#include "freeform/modes/spurious_modes.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "freeform/core/error.hpp"

namespace freeform::modes {

long count_spurious_modes(const SparseMatrix& Hw, const SparseMatrix& M, const VectorX& eigenvalues, long expected_zero) {
  double top = 0;
  for (long i = 0; i < Hw.rows(); ++i) top = std::max(top, Hw.coeff(i, i) / M.coeff(i, i));
  long zero = 0;
  for (long k = 0; k < eigenvalues.size(); ++k) zero += std::abs(eigenvalues(k)) <= 1e-11 * top;
  return std::max(0L, zero - expected_zero);
}

long free_parts(const SparseMatrix& Hw, const rkpm::BasisAtPoints& basis, long* parts) {
  const long K = Hw.rows();
  require(basis.cols == K, "free_parts: the basis must have a column per row of Hw");
  // union-find over the kernels, joined row by row of the basis
  std::vector<long> root(static_cast<size_t>(K));
  std::iota(root.begin(), root.end(), 0L);
  auto find = [&](long k) {
    while (root[size_t(k)] != k) k = root[size_t(k)] = root[size_t(root[size_t(k)])];
    return k;
  };
  for (long p = 0; p < basis.rows; ++p) {
    const long start = basis.row_start[size_t(p)], end = basis.row_start[size_t(p + 1)];
    for (long e = start + 1; e < end; ++e) {
      const long a = find(basis.col[size_t(start)]), b = find(basis.col[size_t(e)]);
      if (a != b) root[size_t(std::max(a, b))] = std::min(a, b);
    }
  }
  std::vector<long> part_of(static_cast<size_t>(K));
  long count = 0;
  std::vector<long> index(static_cast<size_t>(K), -1);
  for (long k = 0; k < K; ++k) {
    const long r = find(k);
    if (index[size_t(r)] < 0) index[size_t(r)] = count++;
    part_of[size_t(k)] = index[size_t(r)];
  }
  if (parts) *parts = count;
  // kernels of different parts share no quadrature point, so Hw couples only kernels of one
  // part and Hw 1_part is, on that part's rows, Hw's row sums
  VectorX row_sum = VectorX::Zero(K), worst = VectorX::Zero(count);
  double largest = 0;
  for (long j = 0; j < Hw.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(Hw, j); it; ++it) {
      row_sum(it.row()) += it.value();
      largest = std::max(largest, std::abs(it.value()));
    }
  for (long k = 0; k < K; ++k) worst(part_of[size_t(k)]) = std::max(worst(part_of[size_t(k)]), std::abs(row_sum(k)));
  long free = 0;
  for (long c = 0; c < count; ++c) free += worst(c) <= 1e-9 * largest;
  return free;
}

}  // namespace freeform::modes
