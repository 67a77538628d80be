// Dropping the kernels the quadrature cannot resolve (modes/underresolved_kernels.hpp).
#include "freeform/modes/underresolved_kernels.hpp"

#include <algorithm>
#include <string>

#include "freeform/core/error.hpp"

namespace freeform::modes {

std::vector<char> resolved_kernels(const rkpm::BasisAtPoints& basis, const VectorX& volumes, double quad_spacing) {
  std::vector<double> mass(size_t(basis.cols), 0.0), stiff(size_t(basis.cols), 0.0);
  for (long p = 0; p < basis.rows; ++p) {
    for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e) {
      mass[size_t(basis.col[size_t(e)])] += volumes(p) * basis.value[size_t(e)] * basis.value[size_t(e)];
      stiff[size_t(basis.col[size_t(e)])] += volumes(p) * basis.gradient[size_t(e)].squaredNorm();
    }
  }
  const double min_length = quad_spacing / 3.14159265358979323846;
  std::vector<char> keep(size_t(basis.cols), 1);
  for (long k = 0; k < basis.cols; ++k)
    if (mass[size_t(k)] < min_length * min_length * stiff[size_t(k)]) keep[size_t(k)] = 0;
  return keep;
}

long drop_kernels(const std::vector<char>& keep, const Points& points, const rkpm::BasisOptions& options,
                  rkpm::KernelSet& kernels, rkpm::BasisAtPoints& basis, rkpm::MomentStats& moment) {
  const long dropped = long(std::count(keep.begin(), keep.end(), 0));
  if (dropped == 0) return 0;
  std::vector<int> renumbered;
  kernels = kernels.subset(keep, &renumbered);
  std::vector<long> affected;  // points a dropped node covered, ascending
  for (long p = 0; p < basis.rows; ++p)
    for (long e = basis.row_start[size_t(p)]; e < basis.row_start[size_t(p + 1)]; ++e)
      if (!keep[size_t(basis.col[size_t(e)])]) { affected.push_back(p); break; }
  Points Xa(long(affected.size()), 3);
  for (size_t i = 0; i < affected.size(); ++i) Xa.row(long(i)) = points.row(affected[i]);
  rkpm::MomentStats again;
  const rkpm::BasisAtPoints redo = rkpm::evaluate_rkpm_basis(kernels, Xa, options, &again);
  if (again.max_condition > moment.max_condition) {
    moment = again;
    moment.worst_point = affected[size_t(again.worst_point)];
  }
  // a re-evaluated row covers the same nodes as the old row less the dropped ones
  basis.keep_columns(renumbered, kernels.size());
  for (size_t i = 0; i < affected.size(); ++i) {
    const long b = basis.row_start[size_t(affected[i])], r = redo.row_start[i];
    require(basis.row_start[size_t(affected[i]) + 1] - b == redo.row_start[i + 1] - r &&
                std::equal(redo.col.begin() + r, redo.col.begin() + redo.row_start[i + 1], basis.col.begin() + b),
            "internal: re-evaluated basis row " + std::to_string(affected[i]) + " covers other nodes");
    std::copy(redo.value.begin() + r, redo.value.begin() + redo.row_start[i + 1], basis.value.begin() + b);
    std::copy(redo.gradient.begin() + r, redo.gradient.begin() + redo.row_start[i + 1], basis.gradient.begin() + b);
  }
  return dropped;
}

}  // namespace freeform::modes
