#pragma once
// The error metric of ../shared/EVALUATION.md, at the same rest points in two runs:
//   normalized MSE = (1/N) sum_i |x_test - x_ref|^2 / L^2,   normalized max = max_i |x_test - x_ref| / L,
// L the longest side of the object's rest bounding box; over a body's quadrature points the
// mean is weighted by their volumes (sim/error_estimate.hpp).
#include <cmath>

#include "freeform/core/error.hpp"
#include "freeform/core/types.hpp"

namespace freeform::sim {

struct ErrorMetrics {
  double normalized_mse = 0;
  double normalized_max = 0;
  long points = 0;  ///< N
  double length = 0;  ///< L (m)
};

inline ErrorMetrics compare_positions(const Points& test, const Points& reference, double length,
                                      const VectorX* weights = nullptr) {
  require(test.rows() == reference.rows(), "compare: the runs have different numbers of probe points");
  require(test.rows() > 0, "compare: no probe points; give the scene object a \"probes\" file");
  require(length > 0, "compare: the object's length must be positive");
  require(!weights || weights->size() == test.rows(), "compare: one weight per point");
  ErrorMetrics m;
  m.points = test.rows();
  m.length = length;
  const VectorX d2 = (test - reference).rowwise().squaredNorm();
  m.normalized_mse = (weights ? weights->dot(d2) / weights->sum() : d2.mean()) / (length * length);
  m.normalized_max = std::sqrt(d2.maxCoeff()) / length;
  return m;
}

}  // namespace freeform::sim
