#pragma once
// RKPM kernel nodes: centres X_k, support radii a_k, and the common scale a of the shifted,
// scaled polynomial basis H((X - X_k) / a) (METHOD.md section 2). A k-d tree (nanoflann)
// answers which kernels cover a point, for any placement, not only grids.
#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "freeform/core/error.hpp"
#include "freeform/core/types.hpp"
#include "freeform/geometry/aabb.hpp"

namespace freeform::rkpm {

class KernelSet {
public:
  KernelSet() = default;
  /// centres: K x 3 (m); radii: K support radii (m); basis_scale: a (m).
  KernelSet(Points centres, VectorX radii, double basis_scale)
      : centres_(std::move(centres)), radii_(std::move(radii)), scale_(basis_scale) {
    require(centres_.rows() == radii_.size(), "kernel centres and radii differ in count");
    require(centres_.rows() > 0, "no RKPM kernels were placed");
    require(scale_ > 0, "the RKPM basis scale must be positive");
    require((radii_.array() > 0).all() && radii_.allFinite(), "every kernel support radius must be positive");
    max_radius_ = radii_.maxCoeff();
    build_tree();
  }
  KernelSet(const KernelSet& other)
      : centres_(other.centres_), radii_(other.radii_), scale_(other.scale_), max_radius_(other.max_radius_) {
    if (centres_.rows() > 0) build_tree();
  }
  KernelSet& operator=(const KernelSet& other) {
    if (this == &other) return *this;
    centres_ = other.centres_;
    radii_ = other.radii_;
    scale_ = other.scale_;
    max_radius_ = other.max_radius_;
    tree_.reset();
    if (centres_.rows() > 0) build_tree();
    return *this;
  }
  // the k-d tree refers to centres_, so a moved set rebuilds it (cheap: K log K)
  KernelSet(KernelSet&& other) noexcept : KernelSet(static_cast<const KernelSet&>(other)) {}
  KernelSet& operator=(KernelSet&& other) noexcept { return *this = static_cast<const KernelSet&>(other); }

  long size() const { return centres_.rows(); }
  const Points& centres() const { return centres_; }
  const VectorX& radii() const { return radii_; }
  double basis_scale() const { return scale_; }
  double max_radius() const { return max_radius_; }

  /// Indices of the kernels whose support contains x (|x - X_k| < a_k), ascending.
  void covering(const double* x, std::vector<std::pair<Eigen::Index, double>>& scratch,
                std::vector<int>& out) const {
    scratch.clear();
    out.clear();
    nanoflann::SearchParams params;
    params.sorted = false;
    tree_->index->radiusSearch(x, max_radius_ * max_radius_, scratch, params);
    for (const auto& [k, d2] : scratch)
      if (d2 < radii_(k) * radii_(k)) out.push_back(int(k));
    std::sort(out.begin(), out.end());
  }

  /// Keeps only the kernels flagged in `keep` (same order). `renumbered`, if given, receives
  /// each old kernel's index in the subset (-1 for the dropped ones).
  KernelSet subset(const std::vector<char>& keep, std::vector<int>* renumbered = nullptr) const {
    long n = 0;
    for (char c : keep) n += c ? 1 : 0;
    Points c(n, 3);
    VectorX r(n);
    if (renumbered) renumbered->assign(size_t(size()), -1);
    long row = 0;
    for (long k = 0; k < size(); ++k)
      if (keep[size_t(k)]) {
        c.row(row) = centres_.row(k);
        r(row) = radii_(k);
        if (renumbered) (*renumbered)[size_t(k)] = int(row);
        ++row;
      }
    return KernelSet(std::move(c), std::move(r), scale_);
  }

private:
  using Tree = nanoflann::KDTreeEigenMatrixAdaptor<Points, 3, nanoflann::metric_L2_Simple>;
  void build_tree() {
    tree_ = std::make_unique<Tree>(3, std::cref(centres_), 16);
    tree_->index->buildIndex();
  }
  Points centres_;
  VectorX radii_;
  double scale_ = 1;
  double max_radius_ = 0;
  std::unique_ptr<Tree> tree_;
};

/// A regular grid of nodes of spacing h over `box`, with `outer_layers` extra layers outside
/// it (kernels just outside the body make the basis more accurate near the boundary,
/// METHOD.md section 7). Every node has support radius radius_factor * h; the basis scale is h.
inline KernelSet grid_kernels(const geometry::AABB& box, double spacing, double radius_factor, int outer_layers = 1) {
  require(spacing > 0 && std::isfinite(spacing), "kernel spacing must be positive; set kernel.spacing");
  require(radius_factor > 0 && std::isfinite(radius_factor), "kernel radius factor must be positive; set kernel.radius");
  Eigen::Array3i n;
  for (int d = 0; d < 3; ++d) n(d) = int(std::ceil(box.extent()(d) / spacing - 1e-9)) + 1 + 2 * outer_layers;
  require(double(n.prod()) < 5e7, "kernel grid too large; increase kernel.spacing");
  // centre the node grid on the box so both ends get the same margin
  Eigen::Vector3d origin;
  for (int d = 0; d < 3; ++d)
    origin(d) = 0.5 * (box.lo(d) + box.hi(d)) - 0.5 * (n(d) - 1) * spacing;
  Points c(long(n.prod()), 3);
  long row = 0;
  for (int k = 0; k < n(2); ++k)
    for (int j = 0; j < n(1); ++j)
      for (int i = 0; i < n(0); ++i) c.row(row++) = (origin + spacing * Eigen::Vector3d(i, j, k)).transpose();
  VectorX radii = VectorX::Constant(c.rows(), radius_factor * spacing);
  return KernelSet(std::move(c), std::move(radii), spacing);
}

}  // namespace freeform::rkpm
