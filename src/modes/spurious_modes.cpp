// Counting spurious zero-energy modes (modes/spurious_modes.hpp).
#include "freeform/modes/spurious_modes.hpp"

#include <algorithm>
#include <cmath>

namespace freeform::modes {

long count_spurious_modes(const SparseMatrix& Hw, const SparseMatrix& M, const VectorX& eigenvalues, long expected_zero) {
  double top = 0;
  for (long i = 0; i < Hw.rows(); ++i) top = std::max(top, Hw.coeff(i, i) / M.coeff(i, i));
  long zero = 0;
  for (long k = 0; k < eigenvalues.size(); ++k) zero += std::abs(eigenvalues(k)) <= 1e-11 * top;
  return std::max(0L, zero - expected_zero);
}

}  // namespace freeform::modes
