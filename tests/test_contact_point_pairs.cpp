// The contact gradient and Hessian of two bodies' point pairs (sim/terms/contact_point_pairs.hpp),
// the Hessian in both of its forms, against the dense sums over rows of J_j^T g_j and J_j^T H_j
// J_j, J_j the 3 x (3 n_a + 3 n_b) Jacobian of the row's relative position y_j built entry by
// entry.
#include "test_support.hpp"

#include <random>

#include <Eigen/Geometry>

#include "freeform/sim/terms/contact_point_pairs.hpp"

using namespace freeform;
using sim::contact::PairHessianForm;
using sim::contact::PointPair;

namespace {

struct Pair {
  MatrixX a_first, a_second;  // 4n x vertices
  Eigen::Matrix3d R_first, R_second;
  std::vector<PointPair> rows;
};

Eigen::Matrix3d random_rotation(std::mt19937& gen) {
  std::normal_distribution<double> n(0, 1);
  return Eigen::Quaterniond(n(gen), n(gen), n(gen), n(gen)).normalized().toRotationMatrix();
}

/// `k` rows between two bodies of `vertices` vertices each: vertex-triangle rows (one weight on
/// the first body, barycentric ones on the second, some zero as on an edge), edge-edge rows and
/// rank-two friction-like Hessians, all symmetric positive semi-definite.
Pair random_pair(long n_first, long n_second, long vertices, long k, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_int_distribution<long> vertex(0, vertices - 1);
  Pair p;
  p.a_first = MatrixX::Random(n_first, vertices);
  p.a_second = MatrixX::Random(n_second, vertices);
  p.R_first = random_rotation(gen);
  p.R_second = random_rotation(gen);
  for (long j = 0; j < k; ++j) {
    PointPair r;
    const int kind = int(j % 3);
    if (kind == 0) {  // vertex against triangle
      r.va = {vertex(gen), 0, 0};
      r.wa = Eigen::Vector3d(1, 0, 0);
      r.vb = {vertex(gen), vertex(gen), vertex(gen)};
      r.wb = Eigen::Vector3d(u(gen), u(gen), j % 2 ? 0.0 : u(gen));
      r.wb /= r.wb.sum();
    } else {  // edge against edge
      const double s = u(gen), t = u(gen);
      r.va = {vertex(gen), vertex(gen), 0};
      r.wa = Eigen::Vector3d(1 - s, s, 0);
      r.vb = {vertex(gen), vertex(gen), 0};
      r.wb = Eigen::Vector3d(1 - t, t, 0);
    }
    r.g = Eigen::Vector3d::Random();
    const Eigen::Vector3d n = Eigen::Vector3d::Random().normalized(), m = Eigen::Vector3d::Random();
    r.H = (1 + u(gen)) * n * n.transpose();
    if (kind == 2) r.H += u(gen) * m * m.transpose();
    p.rows.push_back(r);
  }
  return p;
}

/// The 3 x [first's 3 n_a, second's 3 n_b] Jacobian of row r's y: dy / dZ_first(c, i) = sum_k
/// wa_k a(i, va_k) R_first.col(c), and minus the same on the second.
MatrixX jacobian(const Pair& p, const PointPair& r) {
  const long na = p.a_first.rows(), nb = p.a_second.rows();
  MatrixX J = MatrixX::Zero(3, 3 * (na + nb));
  for (int k = 0; k < 3; ++k)
    for (int c = 0; c < 3; ++c)
      for (long i = 0; i < na; ++i) J.col(c * na + i) += r.wa(k) * p.a_first(i, r.va[size_t(k)]) * p.R_first.col(c);
  for (int k = 0; k < 3; ++k)
    for (int c = 0; c < 3; ++c)
      for (long i = 0; i < nb; ++i) J.col(3 * na + c * nb + i) -= r.wb(k) * p.a_second(i, r.vb[size_t(k)]) * p.R_second.col(c);
  return J;
}

/// sum_j J_j^T H_j J_j over the joint handles.
MatrixX dense_reference(const Pair& p) {
  const long n = 3 * (p.a_first.rows() + p.a_second.rows());
  MatrixX H = MatrixX::Zero(n, n);
  for (const PointPair& r : p.rows) {
    const MatrixX J = jacobian(p, r);
    H += J.transpose() * r.H * J;
  }
  return H;
}

struct Blocks {
  MatrixX first, second, coupling, coupling_transposed;
  PairHessianForm used;
};

Blocks assembled(const Pair& p, PairHessianForm form) {
  const long na = p.a_first.rows(), nb = p.a_second.rows();
  Blocks b;
  b.first = MatrixX::Zero(3 * na, 3 * na);
  b.second = MatrixX::Zero(3 * nb, 3 * nb);
  b.coupling = MatrixX::Zero(3 * na, 3 * nb);
  b.coupling_transposed = MatrixX::Zero(3 * nb, 3 * na);
  std::vector<size_t> all(p.rows.size());
  for (size_t j = 0; j < all.size(); ++j) all[j] = j;
  const sim::contact::PairSide first{p.a_first, p.R_first}, second{p.a_second, p.R_second};
  b.used = sim::contact::add_pair_hessian(first, second, p.rows, all, &b.first, &b.second, &b.coupling, false, form);
  sim::contact::add_pair_hessian(first, second, p.rows, all, nullptr, nullptr, &b.coupling_transposed, true, form);
  return b;
}

void expect_matches_reference(const Pair& p, PairHessianForm form) {
  const long na = p.a_first.rows(), nb = p.a_second.rows();
  const MatrixX H = dense_reference(p);
  const Blocks b = assembled(p, form);
  const double scale = H.cwiseAbs().maxCoeff();
  ASSERT_GT(scale, 0);
  EXPECT_LT((b.first - H.topLeftCorner(3 * na, 3 * na)).cwiseAbs().maxCoeff(), 1e-12 * scale);
  EXPECT_LT((b.second - H.bottomRightCorner(3 * nb, 3 * nb)).cwiseAbs().maxCoeff(), 1e-12 * scale);
  EXPECT_LT((b.coupling - H.topRightCorner(3 * na, 3 * nb)).cwiseAbs().maxCoeff(), 1e-12 * scale);
  EXPECT_LT((b.coupling_transposed - H.bottomLeftCorner(3 * nb, 3 * na)).cwiseAbs().maxCoeff(), 1e-12 * scale);
}

}  // namespace

TEST(ContactPointPairs, BothFormsEqualTheDenseSumOfEachRowsJacobians) {
  // bodies of different handle counts (12 and 8 handles' weights), 40 vertices, 300 rows: each
  // vertex touched by many rows (the faces pressed together of a contact scene)
  const Pair many = random_pair(12, 8, 40, 300, 7);
  expect_matches_reference(many, PairHessianForm::rows);
  expect_matches_reference(many, PairHessianForm::vertices);
  // 5 rows over 400 vertices: each touches vertices no other row does
  const Pair few = random_pair(12, 8, 400, 5, 8);
  expect_matches_reference(few, PairHessianForm::rows);
  expect_matches_reference(few, PairHessianForm::vertices);
}

TEST(ContactPointPairs, TheGradientIsTheSumOfEachRowsJacobianTimesItsForce) {
  const Pair p = random_pair(12, 8, 40, 300, 9);
  const long na = p.a_first.rows(), nb = p.a_second.rows();
  VectorX reference = VectorX::Zero(3 * (na + nb));
  for (const PointPair& r : p.rows) reference += jacobian(p, r).transpose() * r.g;
  sim::HandleMatrix Ga = sim::HandleMatrix::Zero(3, na), Gb = sim::HandleMatrix::Zero(3, nb);
  std::vector<size_t> all(p.rows.size());
  for (size_t j = 0; j < all.size(); ++j) all[j] = j;
  sim::contact::add_pair_gradient({p.a_first, p.R_first}, {p.a_second, p.R_second}, p.rows, all, Ga, Gb);
  // the handle layout of a gradient (3 x n, row r, column i) is the Hessian's r n + i
  VectorX assembled(3 * (na + nb));
  for (int r = 0; r < 3; ++r) {
    assembled.segment(r * na, na) = Ga.row(r).transpose();
    assembled.segment(3 * na + r * nb, nb) = Gb.row(r).transpose();
  }
  EXPECT_LT((assembled - reference).cwiseAbs().maxCoeff(), 1e-12 * reference.cwiseAbs().maxCoeff());
}

TEST(ContactPointPairs, TheCheaperFormIsChosen) {
  // many rows on few vertices: the vertices' form; a few rows each on its own vertices: the rows'
  EXPECT_EQ(assembled(random_pair(12, 8, 40, 300, 7), PairHessianForm::automatic).used, PairHessianForm::vertices);
  EXPECT_EQ(assembled(random_pair(12, 8, 400, 5, 8), PairHessianForm::automatic).used, PairHessianForm::rows);
}
