#pragma once
// Linear blend skinning with n affine handles (METHOD.md section 5):
//   x(X) = X + sum_j W_j(X) Z_j [X; 1],
//   F(X) = I + sum_j Z_j ( [X; 1] gradW_j(X)^T + W_j(X) [I_3; 0] ).
// Stacking the handles as Z = [Z_0 ... Z_{n-1}] (3 x 4n), every sample point gets a 4n-vector
// a = [W_j [X;1]]_j and a 4n x 3 matrix B = [[X;1] gradW_j^T + W_j [I;0]]_j, so that
//   x = X + Z a,   F = I + Z B,
// both linear in Z. The reduced state z of the files is Z handle by handle, each row-major:
// z[12 j + 4 r + c] = Z_j(r, c).

#include "freeform/core/types.hpp"
#include "freeform/modes/skinning_basis.hpp"

namespace freeform::sim {

using HandleMatrix = Eigen::Matrix<double, 3, Eigen::Dynamic>;  ///< Z, 3 x 4n

/// The linear maps of a set of sample points.
struct SkinnedPoints {
  Points rest;   ///< P x 3
  MatrixX a;     ///< 4n x P: column p is a_p
  MatrixX B;     ///< 4n x 3P: columns 3p..3p+2 are B_p (empty when built without gradients)
  long handles = 0;

  long size() const { return rest.rows(); }
  Eigen::Vector3d position(const HandleMatrix& Z, long p) const { return rest.row(p).transpose() + Z * a.col(p); }
  Eigen::Matrix3d deformation_gradient(const HandleMatrix& Z, long p) const {
    return Eigen::Matrix3d::Identity() + Z * B.middleCols<3>(3 * p);
  }
  /// All positions, P x 3.
  Points positions(const HandleMatrix& Z) const {
    Points x = rest;
    x.noalias() += (Z * a).transpose();
    return x;
  }
  /// max_p |D a_p| (m): the largest displacement of the points under a change D of the handles.
  double largest_move(const HandleMatrix& D) const;
};

/// Output points skinned from their handle weights and gradients themselves: 4n numbers a point
/// where SkinnedPoints keeps 16n (a and B), for the millions of points of a capture, and the
/// numbers a renderer needs to deform them on its own (io/skinning_file.hpp).
struct WeightedPoints {
  Points rest;                  ///< P x 3
  modes::HandleWeights weights;  ///< W (P x n) and, for gradients, grad W (P x 3n)
  long size() const { return rest.rows(); }
  /// x_p = X_p + sum_j W_pj Z_j [X_p; 1], P x 3.
  Points positions(const HandleMatrix& Z) const;
  /// F_p = I + sum_j (W_pj Z_j[:, :3] + Z_j [X_p; 1] gradW_pj^T) as rows 3p..3p+2 (needs grad W).
  Eigen::MatrixX3d deformation_gradients(const HandleMatrix& Z) const;
};

/// Builds a and (optionally) B at `points` from handle weights and gradients
/// (`weights` from SkinningBasis::evaluate with the same handle count).
SkinnedPoints skin_points(const Points& points, const modes::HandleWeights& weights, bool with_gradients);

/// z (12n) from Z (3 x 4n), handle by handle, each row-major.
inline VectorX flatten_handles(const HandleMatrix& Z) {
  const long n = Z.cols() / 4;
  VectorX z(12 * n);
  for (long j = 0; j < n; ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) z(12 * j + 4 * r + c) = Z(r, 4 * j + c);
  return z;
}

inline HandleMatrix unflatten_handles(const VectorX& z) {
  const long n = z.size() / 12;
  HandleMatrix Z(3, 4 * n);
  for (long j = 0; j < n; ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) Z(r, 4 * j + c) = z(12 * j + 4 * r + c);
  return Z;
}

}  // namespace freeform::sim
