#pragma once
// Non-negative least squares for fitted cubature (An, Kim and James 2008): min |A w - b| with
// w >= 0, where the columns of A are candidate points and only a few should end up used.
//
// Hand-written (docs/design.md, "Hand-written parts"): Eigen 3.4 has no NNLS (it is only in
// Eigen's unreleased master) and no Debian C++ package offers one. Two pieces:
//  - nnls_gram: Lawson and Hanson's active-set method (Solving Least Squares Problems, 1974,
//    ch. 23) on the normal equations G = A^T A, h = A^T b of a small column set;
//  - GreedyNnls: An et al.'s greedy selection -- add the candidates whose columns are most
//    aligned with the residual, re-solve the NNLS on the selected columns, drop columns whose
//    weight went to zero -- until the relative residual is below a tolerance.
// Both keep a Cholesky factor of the passive columns' Gram matrix and update it as columns join
// and leave (O(p^2) each), so a fit of k points costs O(k^3) instead of O(k^4).
#include <Eigen/Core>

#include <memory>
#include <vector>

namespace freeform::sim {

/// Lawson-Hanson NNLS in Gram form: minimises x^T G x - 2 h^T x over x >= 0, starting from the
/// feasible x (warm start; entries must be >= 0). G symmetric positive semi-definite.
/// Returns the number of outer iterations.
int nnls_gram(const Eigen::MatrixXd& G, const Eigen::VectorXd& h, Eigen::VectorXd& x, int max_iterations = -1);

struct GreedyNnlsResult {
  std::vector<long> columns;  ///< selected columns of A
  Eigen::VectorXd weights;    ///< their weights, all > 0
  double relative_residual = 1;  ///< |A w - b| / |b|
  std::vector<double> residual_history;  ///< after each round of added columns
};

/// An et al.'s greedy NNLS on min |A w - b|, w >= 0. A is single precision (it is streamed once
/// per round to rank the candidates, and the fits aim at 1e-3, far above float rounding); the
/// selected columns, their Gram system and the residual are double.
///
/// Resumable: fit() with a tighter tolerance continues from where the last call stopped. The
/// selection is deterministic and the tolerance only decides when to stop, so this is the fit a
/// fresh call with the tighter tolerance makes, without repeating its first part. A is referenced,
/// not copied: it must outlive the object.
class GreedyNnls {
public:
  GreedyNnls(const Eigen::MatrixXf& A, const Eigen::VectorXd& b);
  ~GreedyNnls();
  GreedyNnls(const GreedyNnls&) = delete;
  GreedyNnls& operator=(const GreedyNnls&) = delete;

  /// Selects columns until |A w - b| <= tolerance |b|, max_columns are selected, or no column
  /// is positively aligned with the residual.
  const GreedyNnlsResult& fit(double tolerance, long max_columns);

private:
  struct State;
  std::unique_ptr<State> s_;
};

/// One fit from scratch: GreedyNnls(A, b).fit(tolerance, max_columns).
GreedyNnlsResult greedy_nnls(const Eigen::MatrixXf& A, const Eigen::VectorXd& b, double tolerance, long max_columns);

}  // namespace freeform::sim
