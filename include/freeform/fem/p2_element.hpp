#pragma once
// The quadratic (P2) tetrahedron of the FEM reference (docs/fem.md): its ten shape functions
// (corners l_i (2 l_i - 1), edge midpoints 4 l_i l_j in barycentric l), their gradients, the
// 4-point quadrature rule of degree 2 and the exact element mass matrix.
#include <array>

#include <Eigen/Core>

namespace freeform::fem::p2 {

using Grad10 = Eigen::Matrix<double, 10, 3>;
inline constexpr int kQuadPoints = 4;

/// The 4-point rule of degree 2 on a tet: barycentric (a, b, b, b) and permutations, weights 1/4.
const std::array<Eigen::Vector4d, kQuadPoints>& quad_barycentric();
/// The P2 shape functions at barycentric l.
Eigen::Matrix<double, 10, 1> shape_values(const Eigen::Vector4d& l);
/// Their gradients at barycentric l, given the gradients of l (rows of gl).
Grad10 shape_gradients(const Eigen::Vector4d& l, const Eigen::Matrix<double, 4, 3>& gl);
/// int_T N_a N_b dV / |T|, exactly.
Eigen::Matrix<double, 10, 10> reference_mass();

}  // namespace freeform::fem::p2
