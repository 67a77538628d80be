#pragma once
// View-dependent colour of 3D Gaussian splats: the real spherical harmonics 3DGS colours with
// (Kerbl et al. 2023, degree <= 3, in its order, constants and signs), the colour they give in
// a direction, and the rotation of a Gaussian's coefficients with its body, so that a rotated
// part shows the colours of its new orientation.
//
// Rotation: each band l spans a space the rotations map to itself, Y_l(R^T d) = M_l Y_l(d), so
// the coefficients a_l of an emission c(d) = a_l . Y_l(d) become a'_l = M_l^T a_l after the body
// turns by R (c'(R d) = c(d)). M_l^T is solved from the basis at 9 fixed directions spread over
// the sphere, pinv(Y_l(D)) Y_l(R^T D): exact up to rounding, as the band is closed under
// rotation (written by hand: no packaged library in the design's list rotates 3DGS's basis).
// Nine is the fewest of a Fibonacci spiral that resolve band 3 (7 do not; the constructor
// checks each band's condition below 10): 1.6 us a Gaussian at degree 3 where 32 took 7.3
// (interleaved in one process on a loaded machine; the same coefficients to 1.1e-15).
#include <array>

#include "freeform/core/types.hpp"

namespace freeform::geometry {

constexpr int kMaxShDegree = 3;

/// The (degree + 1)^2 basis functions at the unit direction d, in 3DGS order: band 0 (f_dc),
/// then the bands 1..degree (f_rest).
void sh_basis(const Eigen::Vector3d& d, int degree, double* values);

/// The degree of a layout with `rest` f_rest_* properties over three colour channels
/// (3 ((degree + 1)^2 - 1) of them): 0 to 3, or -1 when `rest` matches none.
int sh_degree_of_rest_count(long rest);

/// The emitted colour in direction d (unit, from the camera towards the Gaussian) of the
/// coefficients `coefficients` ((degree + 1)^2 x 3: row 0 f_dc, then band by band), before
/// 3DGS's offset of 0.5 and clamping.
Eigen::Vector3d sh_radiance(const Eigen::Matrix<double, Eigen::Dynamic, 3>& coefficients, const Eigen::Vector3d& d);

/// Rotates coefficients of a fixed degree (header comment); set up once per degree.
class ShRotation {
public:
  explicit ShRotation(int degree);
  int degree() const { return degree_; }
  /// Coefficients ((degree + 1)^2 x 3) of the emission after a rotation R of the body.
  void rotate(const Eigen::Matrix3d& R, Eigen::Matrix<double, Eigen::Dynamic, 3>& coefficients) const;

private:
  int degree_;
  Eigen::Matrix<double, Eigen::Dynamic, 3> directions_;  ///< the fixed sample directions D
  std::array<MatrixX, kMaxShDegree + 1> pinv_;           ///< pinv(Y_l(D)) per band
};

/// The rotation of the polar decomposition F = R U (the nearest rotation to F).
Eigen::Matrix3d polar_rotation(const Eigen::Matrix3d& F);

}  // namespace freeform::geometry
