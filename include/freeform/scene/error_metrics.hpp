#pragma once
// The error metric of ../shared/EVALUATION.md, at the same rest points in two runs:
//   normalized MSE = (1/N) sum_i |x_test - x_ref|^2 / L^2,   normalized max = max_i |x_test - x_ref| / L,
// L the longest side of the object's rest bounding box.
#include <cmath>

#include "freeform/core/error.hpp"
#include "freeform/core/types.hpp"

namespace freeform::scene {

struct ErrorMetrics {
  double normalized_mse = 0;
  double normalized_max = 0;
  long points = 0;  ///< N
  double length = 0;  ///< L (m)
};

inline ErrorMetrics compare_positions(const Points& test, const Points& reference, double length) {
  require(test.rows() == reference.rows(), "compare: the runs have different numbers of probe points");
  require(test.rows() > 0, "compare: no probe points; give the scene object a \"probes\" file");
  require(length > 0, "compare: the object's length must be positive");
  ErrorMetrics m;
  m.points = test.rows();
  m.length = length;
  const VectorX d2 = (test - reference).rowwise().squaredNorm();
  m.normalized_mse = d2.mean() / (length * length);
  m.normalized_max = std::sqrt(d2.maxCoeff()) / length;
  return m;
}

}  // namespace freeform::scene
