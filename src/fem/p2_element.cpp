// The quadratic tetrahedron (fem/p2_element.hpp).
#include "freeform/fem/p2_element.hpp"

#include <vector>

#include "freeform/fem/tet_mesh.hpp"

namespace freeform::fem::p2 {

// The 4-point rule of degree 2 on a tet (exact for the P2 stiffness at small strain, whose
// integrand is the product of two linear gradients): barycentric (a, b, b, b) and permutations.
const std::array<Eigen::Vector4d, kQuadPoints>& quad_barycentric() {
  static const std::array<Eigen::Vector4d, kQuadPoints> pts = [] {
    const double a = 0.5854101966249685, b = 0.1381966011250105;
    return std::array<Eigen::Vector4d, kQuadPoints>{Eigen::Vector4d(a, b, b, b), Eigen::Vector4d(b, a, b, b),
                                                   Eigen::Vector4d(b, b, a, b), Eigen::Vector4d(b, b, b, a)};
  }();
  return pts;
}

/// P2 shape functions at barycentric l: corners l_i (2 l_i - 1), edges 4 l_i l_j.
Eigen::Matrix<double, 10, 1> shape_values(const Eigen::Vector4d& l) {
  Eigen::Matrix<double, 10, 1> N;
  for (int i = 0; i < 4; ++i) N(i) = l(i) * (2 * l(i) - 1);
  for (int e = 0; e < 6; ++e) N(4 + e) = 4 * l(kTetEdges[e][0]) * l(kTetEdges[e][1]);
  return N;
}

/// Gradients of the P2 shape functions at barycentric l, given the gradients of l (rows).
Grad10 shape_gradients(const Eigen::Vector4d& l, const Eigen::Matrix<double, 4, 3>& gl) {
  Grad10 G;
  for (int i = 0; i < 4; ++i) G.row(i) = (4 * l(i) - 1) * gl.row(i);
  for (int e = 0; e < 6; ++e) {
    const int i = kTetEdges[e][0], j = kTetEdges[e][1];
    G.row(4 + e) = 4 * (l(i) * gl.row(j) + l(j) * gl.row(i));
  }
  return G;
}

/// int_T N_a N_b dV / |T| for P2, exactly: int l^alpha dV = |T| 3! alpha! / (|alpha| + 3)!.
Eigen::Matrix<double, 10, 10> reference_mass() {
  using Term = std::pair<double, std::array<int, 4>>;
  std::array<std::vector<Term>, 10> poly;
  for (int i = 0; i < 4; ++i) {
    std::array<int, 4> sq{0, 0, 0, 0}, lin{0, 0, 0, 0};
    sq[i] = 2;
    lin[i] = 1;
    poly[i] = {{2.0, sq}, {-1.0, lin}};
  }
  for (int e = 0; e < 6; ++e) {
    std::array<int, 4> m{0, 0, 0, 0};
    m[kTetEdges[e][0]] = 1;
    m[kTetEdges[e][1]] = 1;
    poly[4 + e] = {{4.0, m}};
  }
  auto fact = [](int n) { double f = 1; for (int k = 2; k <= n; ++k) f *= k; return f; };
  Eigen::Matrix<double, 10, 10> R;
  for (int a = 0; a < 10; ++a)
    for (int b = 0; b < 10; ++b) {
      double s = 0;
      for (const auto& [ca, ma] : poly[a])
        for (const auto& [cb, mb] : poly[b]) {
          double num = 6.0;
          int deg = 0;
          for (int k = 0; k < 4; ++k) {
            num *= fact(ma[k] + mb[k]);
            deg += ma[k] + mb[k];
          }
          s += ca * cb * num / fact(deg + 3);
        }
      R(a, b) = s;
    }
  return R;
}


}  // namespace freeform::fem::p2
