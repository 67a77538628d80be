// The Neo-Hookean Hessian's PSD projection (sim/neo_hookean.hpp): out of line because its 9 x 9
// eigen-solve costs every includer seconds to compile and dominates the call anyway.
#include "freeform/sim/neo_hookean.hpp"

#include <Eigen/Eigenvalues>

namespace freeform::sim {

Mat9 NeoHookean::projected_hessian(const Mat3& F) const {
  const Mat9 H = hessian(F);
  Eigen::SelfAdjointEigenSolver<Mat9> eig(H);
  if (eig.eigenvalues().minCoeff() >= 0) return H;
  const Eigen::Matrix<double, 9, 1> d = eig.eigenvalues().cwiseMax(0.0);
  return eig.eigenvectors() * d.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace freeform::sim
