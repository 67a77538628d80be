// Definitions behind geometry/spherical_harmonics.hpp.
#include "freeform/geometry/spherical_harmonics.hpp"

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <cmath>
#include <string>

#include "freeform/core/error.hpp"

namespace freeform::geometry {

namespace {
// the normalisation constants of the real spherical harmonics of bands 0..3, with the signs
// 3DGS folds into them
constexpr double kC0 = 0.28209479177387814;
constexpr double kC1 = 0.4886025119029199;
constexpr double kC2[] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005, -1.0925484305920792,
                          0.5462742152960396};
constexpr double kC3[] = {-0.5900435899266435, 2.890611442640554, -0.4570457994644658, 0.3731763325901154,
                          -0.4570457994644658, 1.445305721320277,  -0.5900435899266435};
constexpr int kSamples = 9;
}  // namespace

void sh_basis(const Eigen::Vector3d& d, int degree, double* v) {
  require(degree >= 0 && degree <= kMaxShDegree, "spherical harmonics: degree must be 0 to 3");
  const double x = d.x(), y = d.y(), z = d.z();
  v[0] = kC0;
  if (degree < 1) return;
  v[1] = -kC1 * y;
  v[2] = kC1 * z;
  v[3] = -kC1 * x;
  if (degree < 2) return;
  const double xx = x * x, yy = y * y, zz = z * z;
  v[4] = kC2[0] * x * y;
  v[5] = kC2[1] * y * z;
  v[6] = kC2[2] * (2 * zz - xx - yy);
  v[7] = kC2[3] * x * z;
  v[8] = kC2[4] * (xx - yy);
  if (degree < 3) return;
  v[9] = kC3[0] * y * (3 * xx - yy);
  v[10] = kC3[1] * x * y * z;
  v[11] = kC3[2] * y * (4 * zz - xx - yy);
  v[12] = kC3[3] * z * (2 * zz - 3 * xx - 3 * yy);
  v[13] = kC3[4] * x * (4 * zz - xx - yy);
  v[14] = kC3[5] * z * (xx - yy);
  v[15] = kC3[6] * x * (xx - 3 * yy);
}

int sh_degree_of_rest_count(long rest) {
  for (int l = 0; l <= kMaxShDegree; ++l)
    if (rest == 3L * ((l + 1) * (l + 1) - 1)) return l;
  return -1;
}

Eigen::Vector3d sh_radiance(const Eigen::Matrix<double, Eigen::Dynamic, 3>& c, const Eigen::Vector3d& d) {
  const long K = c.rows();
  const int degree = int(std::lround(std::sqrt(double(K)))) - 1;
  require(degree >= 0 && degree <= kMaxShDegree && (degree + 1) * (degree + 1) == K,
          "spherical harmonics: the coefficients must have (degree + 1)^2 rows for a degree of 0 to 3");
  double basis[16];
  sh_basis(d, degree, basis);
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (long k = 0; k < K; ++k) out += basis[k] * c.row(k).transpose();
  return out;
}

ShRotation::ShRotation(int degree) : degree_(degree), directions_(kSamples, 3) {
  require(degree >= 0 && degree <= kMaxShDegree, "spherical harmonics: degree must be 0 to 3");
  // a Fibonacci spiral: well spread, so each band's basis at D has full column rank and a
  // small condition number (checked)
  const double golden = 3.0 - std::sqrt(5.0);
  for (int s = 0; s < kSamples; ++s) {
    const double z = 1.0 - (2.0 * s + 1.0) / kSamples, r = std::sqrt(1.0 - z * z), phi = 3.141592653589793 * golden * s;
    directions_.row(s) << r * std::cos(phi), r * std::sin(phi), z;
  }
  for (int l = 1; l <= degree; ++l) {
    MatrixX Y(kSamples, 2 * l + 1);
    double basis[16];
    for (int s = 0; s < kSamples; ++s) {
      sh_basis(directions_.row(s).transpose(), l, basis);
      for (int k = 0; k < 2 * l + 1; ++k) Y(s, k) = basis[l * l + k];
    }
    const Eigen::JacobiSVD<MatrixX> svd(Y);
    const double condition = svd.singularValues()(0) / svd.singularValues()(2 * l);
    require(condition < 10.0, "internal: the spherical-harmonic sample directions are ill-conditioned for band " +
                                  std::to_string(l) + " (condition " + std::to_string(condition) + ")");
    pinv_[size_t(l)] = Y.colPivHouseholderQr().solve(MatrixX::Identity(kSamples, kSamples));
  }
}

void ShRotation::rotate(const Eigen::Matrix3d& R, Eigen::Matrix<double, Eigen::Dynamic, 3>& c) const {
  require(c.rows() == (degree_ + 1) * (degree_ + 1), "spherical harmonics: the coefficients must have (degree + 1)^2 rows");
  if (degree_ == 0) return;
  // the basis at R^T D, all bands at once; every buffer of fixed size (a capture rotates
  // millions of Gaussians a frame, and heap buffers cost as much as the products)
  Eigen::Matrix<double, kSamples, 16, Eigen::RowMajor> E;  // row s: the basis at R^T d_s
  const Eigen::Matrix<double, kSamples, 3> turned = directions_ * R;  // rows (R^T d_s)^T
  for (int s = 0; s < kSamples; ++s) sh_basis(turned.row(s).transpose(), degree_, E.row(s).data());
  for (int l = 1; l <= degree_; ++l) {
    const long first = l * l, width = 2 * l + 1;
    const Eigen::Matrix<double, kSamples, 3> seen = E.middleCols(first, width).lazyProduct(c.middleRows(first, width));
    c.middleRows(first, width) = pinv_[size_t(l)].lazyProduct(seen);
  }
}

Eigen::Matrix3d polar_rotation(const Eigen::Matrix3d& F) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  if ((U * svd.matrixV().transpose()).determinant() < 0) U.col(2) = -U.col(2);  // an inverted F: the nearest proper rotation
  return U * svd.matrixV().transpose();
}

}  // namespace freeform::geometry
