#pragma once
// Shared matrix shapes. Point sets are N x 3, one point per row (as in libigl), in metres.
#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace freeform {

template <typename Scalar>
using PointsT = Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Points = PointsT<double>;
using Vec3 = Eigen::Vector3d;
using VectorX = Eigen::VectorXd;
using MatrixX = Eigen::MatrixXd;
/// Row-major dense matrix: the in-memory layout of HDF5 datasets.
using RowMatrixX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using SparseMatrix = Eigen::SparseMatrix<double>;
using SparseRowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;

}  // namespace freeform
