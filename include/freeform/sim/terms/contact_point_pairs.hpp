#pragma once
// The gradient and Hessian of contacts between the points of two skinned bodies, mapped to their
// handles (object_contact_term.hpp). A contact's point on each body is a combination of up to
// three of its vertices, u = sum_k w_k a_vk in handle space, so the rows' Gauss-Newton Hessian
// is sum_j (R^T H_j R') (x) u_j u_j'^T. Summed row by row, each of its 21 coefficient blocks
// (6 per body, 9 coupling them) is one product U diag(c) U'^T of the rows' maps, whose cost
// grows with the rows; with each row's map scattered onto its own vertices first, the product's
// inner dimension is the vertices the rows touch instead. Two faces pressed together touch each
// vertex from two to three rows (its own against the other face, the other face's vertices
// against the triangles around it, friction on each), so the vertex form is the cheaper one
// there, and the row form where a few rows touch a triangle's three vertices each.
#include <Eigen/Core>

#include <array>
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim::contact {

/// A world-space contact between a point of body `a` and one of body `b`, each a combination of
/// up to three of its vertices (a vertex and a triangle's closest point, or two edges' closest
/// points): its energy's gradient g and Hessian H in y = sum_k wa_k x_va_k - sum_k wb_k x_vb_k.
/// A zero weight names no vertex.
struct PointPair {
  long a = 0, b = 0;
  std::array<long, 3> va{}, vb{};
  Eigen::Vector3d wa = Eigen::Vector3d::Zero(), wb = Eigen::Vector3d::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
};

/// How add_pair_hessian sums the rows.
enum class PairHessianForm {
  automatic,  ///< the one with fewer flops for the rows given
  rows,       ///< a product of the rows' maps per coefficient block: cost ~ rows
  vertices,   ///< coefficients summed onto pairs of the vertices first: cost ~ vertices touched
};

/// One body of the pair: its vertices' skinning weights (4n x vertices, column per vertex) and
/// the rotation of its placement (object frame -> world).
struct PairSide {
  const MatrixX& a;
  Eigen::Matrix3d rotation;
};

/// Adds the gradient of the rows `group` of `rows` (all between the first body's points and the
/// second's): R_a^T g_j u_j^T to `first_gradient` (3 x n_a) and -R_b^T g_j u'_j^T to
/// `second_gradient`, the rows' forces gathered on their vertices and mapped in one product.
void add_pair_gradient(const PairSide& first, const PairSide& second, const std::vector<PointPair>& rows,
                       const std::vector<size_t>& group, Eigen::Ref<HandleMatrix> first_gradient,
                       Eigen::Ref<HandleMatrix> second_gradient);

/// Adds the Hessian of the rows `group` of `rows` (all between the first body's points, wa/va,
/// and the second's, wb/vb) to the first body's block `first` (3 n_a x 3 n_a, layout r n_a + c
/// with n_a = a.rows()), the second's `second`, and their coupling `coupling` (3 n_a x 3 n_b:
/// the first body's rows; its transpose, 3 n_b x 3 n_a, when `coupling_transposed`). Each may
/// be null. Returns the form it used.
PairHessianForm add_pair_hessian(const PairSide& first, const PairSide& second, const std::vector<PointPair>& rows,
                                 const std::vector<size_t>& group, MatrixX* first_block, MatrixX* second_block,
                                 MatrixX* coupling, bool coupling_transposed,
                                 PairHessianForm form = PairHessianForm::automatic);

}  // namespace freeform::sim::contact
