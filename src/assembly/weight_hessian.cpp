// Definitions behind assembly/weight_hessian.hpp (METHOD.md section 3).
#include "freeform/assembly/weight_hessian.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <vector>

namespace freeform::assembly {

WeightSpaceMatrices assemble_weight_space(const rkpm::BasisAtPoints& basis, const VectorX& stiffness_weight,
                                          const VectorX& mass_weight) {
  const long P = basis.rows, K = basis.cols;
  // transpose structure: for column i, the entries (point, offset) that touch it
  std::vector<long> col_start(static_cast<size_t>(K + 1), 0);
  for (int c : basis.col) ++col_start[size_t(c + 1)];
  for (long i = 0; i < K; ++i) col_start[size_t(i + 1)] += col_start[size_t(i)];
  std::vector<std::pair<long, long>> col_entries(static_cast<size_t>(col_start.back()));
  {
    std::vector<long> fill(col_start.begin(), col_start.end() - 1);
    for (long p = 0; p < P; ++p)
      for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e)
        col_entries[size_t(fill[size_t(basis.col[size_t(e)])]++)] = {p, e};
  }

  struct Accumulator {
    std::vector<double> h, m;
    std::vector<char> touched_flag;
    std::vector<int> touched;
  };
  tbb::enumerable_thread_specific<Accumulator> local([K] {
    Accumulator a;
    a.h.assign(size_t(K), 0.0);
    a.m.assign(size_t(K), 0.0);
    a.touched_flag.assign(size_t(K), 0);
    return a;
  });
  std::vector<std::vector<int>> row_cols(static_cast<size_t>(K));
  std::vector<std::vector<double>> row_h(static_cast<size_t>(K)), row_m(static_cast<size_t>(K));

  tbb::parallel_for(tbb::blocked_range<long>(0, K, 16), [&](const tbb::blocked_range<long>& range) {
    Accumulator& acc = local.local();
    for (long i = range.begin(); i != range.end(); ++i) {
      for (long t = col_start[size_t(i)]; t < col_start[size_t(i + 1)]; ++t) {
        const auto [p, ei] = col_entries[size_t(t)];
        const double wh = stiffness_weight(p), wm = mass_weight(p);
        const Eigen::Vector3d gi = wh * basis.gradient[size_t(ei)];
        const double vi = wm * basis.value[size_t(ei)];
        // symmetric: only columns j >= i (rows are sorted, so from i's own entry on)
        for (long e = ei; e < basis.row_start[size_t(p + 1)]; ++e) {
          const int j = basis.col[size_t(e)];
          if (!acc.touched_flag[size_t(j)]) { acc.touched_flag[size_t(j)] = 1; acc.touched.push_back(j); }
          acc.h[size_t(j)] += gi.dot(basis.gradient[size_t(e)]);
          acc.m[size_t(j)] += vi * basis.value[size_t(e)];
        }
      }
      std::sort(acc.touched.begin(), acc.touched.end());
      auto& cols = row_cols[size_t(i)];
      auto& hv = row_h[size_t(i)];
      auto& mv = row_m[size_t(i)];
      cols = acc.touched;
      hv.resize(cols.size());
      mv.resize(cols.size());
      for (size_t c = 0; c < cols.size(); ++c) {
        const size_t j = size_t(cols[c]);
        hv[c] = acc.h[j];
        mv[c] = acc.m[j];
        acc.h[j] = acc.m[j] = 0.0;
        acc.touched_flag[j] = 0;
      }
      acc.touched.clear();
    }
  });

  // mirror the upper triangle (row i, columns j >= i) into full compressed column storage
  auto build = [&](const std::vector<std::vector<double>>& values) {
    std::vector<Eigen::Triplet<double>> t;
    size_t count = 0;
    for (const auto& r : row_cols) count += 2 * r.size();
    t.reserve(count);
    for (long i = 0; i < K; ++i)
      for (size_t c = 0; c < row_cols[size_t(i)].size(); ++c) {
        const int j = row_cols[size_t(i)][c];
        const double v = values[size_t(i)][c];
        t.emplace_back(int(i), j, v);
        if (j != i) t.emplace_back(j, int(i), v);
      }
    SparseMatrix A(K, K);
    A.setFromTriplets(t.begin(), t.end());
    return A;
  };
  WeightSpaceMatrices out;
  out.hessian = build(row_h);
  out.mass = build(row_m);
  return out;
}

}  // namespace freeform::assembly
