// The contact terms' shared assembly (include/freeform/sim/terms/contact_barrier.hpp).
#include "freeform/sim/terms/contact_barrier.hpp"

namespace freeform::sim::contact {

void add_sample_terms(const MatrixX& A, const std::vector<Eigen::Vector3d>& gradients,
                      const std::vector<Eigen::Matrix3d>& coefficients, HandleMatrix* gradient, MatrixX* hessian) {
  const long N4 = A.rows(), k = A.cols();
  if (k == 0) return;
  if (gradient) {
    Eigen::Matrix<double, 3, Eigen::Dynamic> G(3, k);
    for (long j = 0; j < k; ++j) G.col(j) = gradients[size_t(j)];
    gradient->noalias() += G * A.transpose();
  }
  if (hessian) {
    VectorX c(k);
    for (int r = 0; r < 3; ++r)
      for (int rr = r; rr < 3; ++rr) {
        for (long j = 0; j < k; ++j) c(j) = coefficients[size_t(j)](r, rr);
        if (c.isZero(0)) continue;
        const MatrixX block = A * c.asDiagonal() * A.transpose();
        hessian->block(r * N4, rr * N4, N4, N4) += block;
        if (rr != r) hessian->block(rr * N4, r * N4, N4, N4) += block;  // c_j is symmetric
      }
  }
}

}  // namespace freeform::sim::contact
