// Definitions behind sim/terms/contact_point_pairs.hpp: the gradient of a pair's contact rows,
// the two ways of summing them onto the handles' Hessian blocks, and the flop count that picks one.
#include "freeform/sim/terms/contact_point_pairs.hpp"

#include <algorithm>

namespace freeform::sim::contact {

namespace {

/// The rows' coefficients in the bodies' own frames: y moves by R_a dx on the first body and by
/// -R_b dx on the second (the minus is in the second body's weights).
struct Coefficients {
  std::vector<Eigen::Matrix3d> aa, ab, bb;
};

Coefficients coefficients(const PairSide& first, const PairSide& second, const std::vector<PointPair>& rows,
                          const std::vector<size_t>& group) {
  Coefficients c;
  const Eigen::Matrix3d &Ra = first.rotation, &Rb = second.rotation;
  for (size_t j : group) {
    const Eigen::Matrix3d& H = rows[j].H;
    c.aa.push_back(Ra.transpose() * H * Ra);
    c.ab.push_back(Ra.transpose() * H * Rb);
    c.bb.push_back(Rb.transpose() * H * Rb);
  }
  return c;
}

/// Adds P to block (r, rr) of a coupling (first body's rows), or its transpose to block (rr, r)
/// of the transposed one.
void add_coupling(MatrixX& coupling, bool transposed, int r, int rr, long na, long nb, const MatrixX& P) {
  if (transposed) coupling.block(rr * nb, r * na, nb, na) += P.transpose();
  else coupling.block(r * na, rr * nb, na, nb) += P;
}

/// u = sign sum_k w_k a_vk, the handle-space map of one side of a row.
VectorX point_map(const MatrixX& a, const std::array<long, 3>& v, const Eigen::Vector3d& w, double sign) {
  VectorX u = VectorX::Zero(a.rows());
  for (int k = 0; k < 3; ++k)
    if (w(k) != 0) u += (sign * w(k)) * a.col(v[size_t(k)]);
  return u;
}

void by_rows(const PairSide& first, const PairSide& second, const std::vector<PointPair>& rows, const std::vector<size_t>& group,
             const Coefficients& cs, MatrixX* first_block, MatrixX* second_block, MatrixX* coupling, bool transposed) {
  const long k = long(group.size()), na = first.a.rows(), nb = second.a.rows();
  MatrixX Ua(na, k), Ub(nb, k);
  for (long j = 0; j < k; ++j) {
    const PointPair& p = rows[group[size_t(j)]];
    Ua.col(j) = point_map(first.a, p.va, p.wa, 1);
    Ub.col(j) = point_map(second.a, p.vb, p.wb, -1);
  }
  VectorX c(k);
  MatrixX T, P;
  // block (r, rr) of a body's own part is U diag(c_j(r, rr)) U^T; the c_j are symmetric, so
  // block (rr, r) is the same matrix: six products per body instead of nine
  const auto own = [&](MatrixX& H, const MatrixX& U, const std::vector<Eigen::Matrix3d>& cc) {
    const long n = U.rows();
    for (int r = 0; r < 3; ++r)
      for (int rr = r; rr < 3; ++rr) {
        for (long j = 0; j < k; ++j) c(j) = cc[size_t(j)](r, rr);
        T.noalias() = U * c.asDiagonal();
        P.noalias() = T * U.transpose();
        H.block(r * n, rr * n, n, n) += P;
        if (rr != r) H.block(rr * n, r * n, n, n) += P.transpose();
      }
  };
  if (first_block) own(*first_block, Ua, cs.aa);
  if (second_block) own(*second_block, Ub, cs.bb);
  if (coupling)
    for (int r = 0; r < 3; ++r)
      for (int rr = 0; rr < 3; ++rr) {
        for (long j = 0; j < k; ++j) c(j) = cs.ab[size_t(j)](r, rr);
        T.noalias() = Ua * c.asDiagonal();
        P.noalias() = T * Ub.transpose();
        add_coupling(*coupling, transposed, r, rr, na, nb, P);
      }
}

/// The vertices (sorted, once each) that the rows' side `of_first` combines with a weight.
std::vector<long> touched(const std::vector<PointPair>& rows, const std::vector<size_t>& group, bool of_first) {
  std::vector<long> out;
  for (size_t j : group)
    for (int k = 0; k < 3; ++k)
      if ((of_first ? rows[j].wa(k) : rows[j].wb(k)) != 0) out.push_back(of_first ? rows[j].va[size_t(k)] : rows[j].vb[size_t(k)]);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

long local(const std::vector<long>& vertices, long v) {
  return long(std::lower_bound(vertices.begin(), vertices.end(), v) - vertices.begin());
}

void by_vertices(const PairSide& first, const PairSide& second, const std::vector<PointPair>& rows, const std::vector<size_t>& group,
                 const Coefficients& cs, const std::vector<long>& va, const std::vector<long>& vb, MatrixX* first_block,
                 MatrixX* second_block, MatrixX* coupling, bool transposed) {
  const long na = first.a.rows(), nb = second.a.rows(), nva = long(va.size()), nvb = long(vb.size()), k = long(group.size());
  MatrixX Aa(na, nva), Ab(nb, nvb);  // the touched vertices' skinning weights
  for (long p = 0; p < nva; ++p) Aa.col(p) = first.a.col(va[size_t(p)]);
  for (long q = 0; q < nvb; ++q) Ab.col(q) = second.a.col(vb[size_t(q)]);
  // block (r, rr) = A Y^(r, rr) with Y^(r, rr)(p, :) = sum_j w_jp c_j(r, rr) u'_j^T, one row per
  // touched vertex: each row's map u'_j scattered onto its own vertices, then one product whose
  // inner dimension is the vertices, not the rows. Y holds the 3 x 3 blocks side by side:
  // rows r nv + p, columns rr n' + c.
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor Yaa = first_block ? RowMajor::Zero(3 * nva, 3 * na) : RowMajor(), Ybb = second_block ? RowMajor::Zero(3 * nvb, 3 * nb) : RowMajor();
  RowMajor Yab = coupling ? RowMajor::Zero(3 * nva, 3 * nb) : RowMajor();
  VectorX ua(na), ub(nb);
  for (long j = 0; j < k; ++j) {
    const PointPair& row = rows[group[size_t(j)]];
    ua = point_map(first.a, row.va, row.wa, 1);
    ub = point_map(second.a, row.vb, row.wb, -1);
    for (int p = 0; p < 3; ++p) {
      if (row.wa(p) != 0) {
        const long l = local(va, row.va[size_t(p)]);
        for (int r = 0; r < 3; ++r)
          for (int rr = 0; rr < 3; ++rr) {
            if (first_block && rr >= r) Yaa.row(r * nva + l).segment(rr * na, na) += (row.wa(p) * cs.aa[size_t(j)](r, rr)) * ua.transpose();
            if (coupling) Yab.row(r * nva + l).segment(rr * nb, nb) += (row.wa(p) * cs.ab[size_t(j)](r, rr)) * ub.transpose();
          }
      }
      if (second_block && row.wb(p) != 0) {
        const long l = local(vb, row.vb[size_t(p)]);
        for (int r = 0; r < 3; ++r)
          for (int rr = r; rr < 3; ++rr) Ybb.row(r * nvb + l).segment(rr * nb, nb) -= (row.wb(p) * cs.bb[size_t(j)](r, rr)) * ub.transpose();
      }
    }
  }
  MatrixX P;
  const auto own = [&](MatrixX& H, const MatrixX& A, const RowMajor& Y) {
    const long n = A.rows(), nv = A.cols();
    for (int r = 0; r < 3; ++r)
      for (int rr = r; rr < 3; ++rr) {
        P.noalias() = A * Y.block(r * nv, rr * n, nv, n);
        // c_j symmetric: block (rr, r) is the transpose of block (r, rr)
        H.block(r * n, rr * n, n, n) += P;
        if (rr != r) H.block(rr * n, r * n, n, n) += P.transpose();
      }
  };
  if (first_block) own(*first_block, Aa, Yaa);
  if (second_block) own(*second_block, Ab, Ybb);
  if (coupling)
    for (int r = 0; r < 3; ++r)
      for (int rr = 0; rr < 3; ++rr) {
        P.noalias() = Aa * Yab.block(r * nva, rr * nb, nva, nb);
        add_coupling(*coupling, transposed, r, rr, na, nb, P);
      }
}

}  // namespace

void add_pair_gradient(const PairSide& first, const PairSide& second, const std::vector<PointPair>& rows,
                       const std::vector<size_t>& group, Eigen::Ref<HandleMatrix> first_gradient,
                       Eigen::Ref<HandleMatrix> second_gradient) {
  if (group.empty()) return;
  const auto side = [&](const PairSide& body, bool of_first, Eigen::Ref<HandleMatrix> gradient) {
    const std::vector<long> v = touched(rows, group, of_first);
    Eigen::Matrix<double, 3, Eigen::Dynamic> F = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, long(v.size()));
    for (size_t j : group)
      for (int k = 0; k < 3; ++k) {
        const double w = of_first ? rows[j].wa(k) : -rows[j].wb(k);
        if (w != 0) F.col(local(v, of_first ? rows[j].va[size_t(k)] : rows[j].vb[size_t(k)])) += w * rows[j].g;
      }
    MatrixX A(body.a.rows(), long(v.size()));
    for (size_t p = 0; p < v.size(); ++p) A.col(long(p)) = body.a.col(v[p]);
    gradient.noalias() += body.rotation.transpose() * (F * A.transpose());
  };
  side(first, true, first_gradient);
  side(second, false, second_gradient);
}

PairHessianForm add_pair_hessian(const PairSide& first, const PairSide& second, const std::vector<PointPair>& rows,
                                 const std::vector<size_t>& group, MatrixX* first_block, MatrixX* second_block, MatrixX* coupling,
                                 bool coupling_transposed, PairHessianForm form) {
  if (group.empty() || !(first_block || second_block || coupling))
    return form == PairHessianForm::automatic ? PairHessianForm::rows : form;
  const Coefficients cs = coefficients(first, second, rows, group);
  const std::vector<long> va = touched(rows, group, true), vb = touched(rows, group, false);
  if (form == PairHessianForm::automatic) {
    // the products' flops of each form: the rows' own n x k x n' per block; the vertices' n x
    // nv x n' and the scatter of each row's map onto its (at most three) vertices
    const double na = double(first.a.rows()), nb = double(second.a.rows()), k = double(group.size());
    const double nva = double(va.size()), nvb = double(vb.size());
    const double own_a = first_block ? 6 * na * na : 0, own_b = second_block ? 6 * nb * nb : 0, across = coupling ? 9 * na * nb : 0;
    const double by_row = k * (own_a + own_b + across);
    const double scatter = 3 * k * ((first_block ? 6 * na : 0) + (second_block ? 6 * nb : 0) + (coupling ? 9 * nb : 0));
    const double by_vertex = nva * (own_a + across) + nvb * own_b + scatter;
    form = by_vertex < by_row ? PairHessianForm::vertices : PairHessianForm::rows;
  }
  if (form == PairHessianForm::vertices) by_vertices(first, second, rows, group, cs, va, vb, first_block, second_block, coupling, coupling_transposed);
  else by_rows(first, second, rows, group, cs, first_block, second_block, coupling, coupling_transposed);
  return form;
}

}  // namespace freeform::sim::contact
