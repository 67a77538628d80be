// Definitions behind sim/terms/collider_contact_term.hpp: the collider's triangles in a uniform
// grid of its own frame (built once; samples are moved into that frame, distances do not change
// under the pose), closest points on triangles, the barrier and friction per sample, and the
// conservative advancement that bounds Newton steps and collider motion.
#include "freeform/sim/terms/collider_contact_term.hpp"

#include <algorithm>
#include <array>
#include <map>
#include <cmath>
#include <limits>
#include <sstream>

#include "freeform/core/error.hpp"
#include "freeform/geometry/triangle_distance.hpp"
#include "freeform/geometry/triangle_grid.hpp"
#include "freeform/sim/terms/contact_barrier.hpp"

namespace freeform::sim {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
using contact::kKeptGap;
using contact::kTouching;

}  // namespace

struct ColliderContactTerm::Impl {
  ColliderContact contact;
  std::string name;
  SkinnedPoints samples;
  MatrixX a_transposed;  // samples.a^T (N x 4n): positions as one tall product, not a wide one
  double weight = 0;     // w_i = 1 / N

  /// Every sample's position at Z (N x 3). rest + a^T Z^T reads the tall a^T once per column of
  /// Z^T; the wide Z a made Eigen repack a (4n x N) at every call, the largest cost of a resting
  /// step in a profile.
  Points positions(const HandleMatrix& Z) const {
    Points x = samples.rest;
    x += contact::sample_moves(a_transposed, Z);
    return x;
  }
  // the collider in its own frame, and the grid of its triangles' boxes
  Points V;
  Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor> F;
  geometry::TriangleGrid grid;
  Eigen::Vector3d lo, hi;  // the collider's box
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> normals;  // unit normal per triangle (zero when degenerate)
  VectorX offsets;                                                     // normal . vertex

  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  // lagged at the step's start: per sample in contact, its normal force, normal and tangent
  // frame (object frame), position, and the collider's material point it touched (own frame)
  Eigen::Isometry3d start_pose = Eigen::Isometry3d::Identity();
  double eps = 0;
  VectorX lagged_normal;
  std::vector<Eigen::Matrix<double, 3, 2>> tangents;
  Points start, touched;

  void candidates(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double margin, std::vector<int>& out) const {
    grid.candidates(a, b, margin, out);
  }

  struct Nearest {
    double distance = kInf;
    Eigen::Vector3d point = Eigen::Vector3d::Zero();  // own frame
    bool on_face = false;
  };

  /// The nearest point of `triangles` to q (own frame). A triangle farther from q than `radius`
  /// along its normal is skipped before its closest point is found: large triangles (a floor, a
  /// box's walls) are candidates of every query near them.
  Nearest nearest(const Eigen::Vector3d& q, const std::vector<int>& triangles, double radius = kInf) const {
    Nearest best;
    for (int t : triangles) {
      if (std::abs(normals.row(t).dot(q) - offsets(t)) > radius) continue;
      const geometry::ClosestPoint c =
          geometry::closest_on_triangle(q, V.row(F(t, 0)).transpose(), V.row(F(t, 1)).transpose(), V.row(F(t, 2)).transpose());
      const double d = (q - c.point).norm();
      if (d < best.distance) best = {d, c.point, c.on_face};
    }
    return best;
  }

  /// The nearest point within `radius` of q (own frame); distance infinity when none is.
  Nearest nearest_within(const Eigen::Vector3d& q, double radius) const {
    thread_local std::vector<int> tri;
    candidates(q, q, radius, tri);
    Nearest best = nearest(q, tri, radius);
    if (best.distance > radius) best.distance = kInf;
    return best;
  }

  Eigen::Vector3d to_own(const Eigen::Vector3d& x) const { return pose.inverse() * x; }

  double distance_to(int t, const Eigen::Vector3d& q) const {
    return (q - geometry::closest_on_triangle(q, V.row(F(t, 0)).transpose(), V.row(F(t, 1)).transpose(), V.row(F(t, 2)).transpose()).point)
        .norm();
  }

  /// CCD along the straight path q0 + s dq, s in [0, 1]: the largest s up to which the distance
  /// to every triangle stays at or above `floor_gap`. The distance to a triangle (a convex set)
  /// is convex along a line, so its minimum on the path is found by golden-section search and
  /// its first crossing of the floor, before that minimum, by bisection; a triangle the path
  /// cannot come within floor_gap of (distance minus path length, 1-Lipschitz) is skipped.
  double advance(const Eigen::Vector3d& q0, const Eigen::Vector3d& dq, const std::vector<int>& triangles,
                 double floor_gap) const {
    const double length = dq.norm();
    if (length == 0) return 1;
    double safe = 1;
    for (int t : triangles) {
      const auto f = [&](double s) { return distance_to(t, q0 + s * dq); };
      if (f(0) - safe * length > floor_gap) continue;
      // golden-section search for the minimum of the convex f on [0, safe]
      const double g = 0.5 * (std::sqrt(5.0) - 1);
      double a = 0, b = safe, c = b - g * (b - a), d = a + g * (b - a), fc = f(c), fd = f(d);
      for (int it = 0; it < 60 && b - a > 1e-10; ++it) {
        if (fc < fd) {
          b = d, d = c, fd = fc, c = b - g * (b - a), fc = f(c);
        } else {
          a = c, c = d, fc = fd, d = a + g * (b - a), fd = f(d);
        }
      }
      double s_min = 0.5 * (a + b);
      if (f(safe) < f(s_min)) s_min = safe;
      if (f(s_min) >= floor_gap) continue;
      // f falls from f(0) >= floor_gap to below it at s_min: the first crossing by bisection
      double lo = 0, hi = s_min;
      for (int it = 0; it < 60 && hi - lo > 1e-12; ++it) {
        const double mid = 0.5 * (lo + hi);
        (f(mid) >= floor_gap ? lo : hi) = mid;
      }
      safe = std::min(safe, lo);
    }
    return safe;
  }

  /// Per sample: energy, gradient in x and Hessian coefficient; false when it touches nothing.
  bool sample_terms(long i, const Eigen::Vector3d& x, bool project, bool friction_bound, double& energy, Eigen::Vector3d& g,
                    Eigen::Matrix3d* coefficient) const {
    const double dh = contact.distance;
    const bool rubbing = eps > 0 && lagged_normal(i) > 0;
    const Eigen::Vector3d q = to_own(x);
    if ((q.array() < lo.array() - dh).any() || (q.array() > hi.array() + dh).any()) {
      if (!rubbing) return false;
    }
    const Nearest n = nearest_within(q, dh);
    if (!(n.distance > 0)) {
      energy = kInf;
      return false;
    }
    const bool touching = n.distance < dh;
    if (!touching && !rubbing) return false;
    energy = 0;
    g.setZero();
    if (coefficient) coefficient->setZero();
    if (touching) {
      const double kw = contact.stiffness * weight, d = n.distance;
      const Eigen::Vector3d normal = pose.linear() * ((q - n.point) / d);
      const double slope = contact::barrier_slope(d, dh);
      energy += kw * contact::barrier(d, dh);
      g += kw * slope * normal;
      if (coefficient) {
        *coefficient += kw * contact::barrier_curvature(d, dh) * (normal * normal.transpose());
        // the distance's own curvature at an edge or a vertex: (I - n n^T) / d, times b' < 0
        if (!n.on_face && !project)
          *coefficient += kw * slope / d * (Eigen::Matrix3d::Identity() - normal * normal.transpose());
      }
    }
    if (rubbing) {
      const double scale = contact.friction * lagged_normal(i);
      const Eigen::Vector3d y_now = pose * touched.row(i).transpose(), y_start = start_pose * touched.row(i).transpose();
      const Eigen::Vector2d u = tangents[size_t(i)].transpose() * ((x - start.row(i).transpose()) - (y_now - y_start));
      const contact::SlipPotential f = contact::slip_potential(u, eps, friction_bound);
      energy += scale * f.value;
      g += scale * (tangents[size_t(i)] * f.gradient);
      if (coefficient) *coefficient += scale * (tangents[size_t(i)] * f.hessian * tangents[size_t(i)].transpose());
    }
    return true;
  }
};

ColliderContactTerm::ColliderContactTerm(const geometry::TriangleMesh& mesh, const ColliderContact& contact,
                                         SkinnedPoints samples, const HandleMatrix& Z, const Eigen::Isometry3d& pose,
                                         std::string name)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.contact = contact;
  s.name = std::move(name);
  require(mesh.F.rows() > 0 && mesh.V.allFinite(), s.name + " has no triangles (or non-finite vertices)");
  require(contact.stiffness > 0 && std::isfinite(contact.stiffness), s.name + ": the contact stiffness must be positive");
  require(contact.distance > 0 && std::isfinite(contact.distance), s.name + ": the contact distance must be positive");
  require(contact.friction >= 0 && std::isfinite(contact.friction), s.name + ": the friction coefficient must be >= 0");
  require(contact.friction == 0 || contact.slip_velocity > 0, s.name + ": friction needs a positive slip velocity");
  require(samples.size() > 0, s.name + ": contact needs at least one surface sample");
  s.samples = std::move(samples);
  s.a_transposed = s.samples.a.transpose();
  s.weight = 1.0 / double(s.samples.size());
  s.V = mesh.V;
  s.F = mesh.F;
  s.grid = geometry::TriangleGrid(geometry::TriangleGrid::boxes_of(s.V, s.F));
  s.lo = s.grid.lo();
  s.hi = s.grid.hi();
  s.normals.setZero(s.F.rows(), 3);
  s.offsets.setZero(s.F.rows());
  for (long t = 0; t < s.F.rows(); ++t) {
    const Eigen::Vector3d a = s.V.row(s.F(t, 0)).transpose();
    const Eigen::Vector3d n = (s.V.row(s.F(t, 1)).transpose() - a).cross(s.V.row(s.F(t, 2)).transpose() - a);
    if (n.norm() > 0) s.normals.row(t) = n.normalized().transpose();
    s.offsets(t) = s.normals.row(t).dot(a);
  }
  s.pose = pose;
  // no sample may start on the collider or, for a closed one, inside it (winding number)
  const Points X = s.positions(Z);
  const bool closed = geometry::is_closed_surface(mesh);
  for (long i = 0; i < X.rows(); ++i) {
    const Eigen::Vector3d q = s.to_own(X.row(i).transpose());
    const double d = s.nearest_within(q, s.contact.distance).distance;
    double winding = 0;
    if (closed && (q.array() >= s.lo.array()).all() && (q.array() <= s.hi.array()).all())
      for (long t = 0; t < s.F.rows(); ++t)
        winding += geometry::solid_angle(q, s.V.row(s.F(t, 0)).transpose(), s.V.row(s.F(t, 1)).transpose(), s.V.row(s.F(t, 2)).transpose());
    const bool inside = std::abs(winding) > 2 * M_PI;
    if (!(d > kTouching * s.contact.distance) || inside) {
      const Eigen::Vector3d x = X.row(i).transpose();
      std::ostringstream msg;
      msg << "the object starts " << (inside ? "inside " : "touching ") << s.name << ": its surface point (" << x.x() << ", "
          << x.y() << ", " << x.z() << ") is " << (inside ? "inside it" : "on it")
          << "; move the object or the collider (contact needs a gap of at least a thousandth of the barrier distance at the start)";
      throw Error(msg.str());
    }
  }
  begin_step(Z, 0);
}

ColliderContactTerm::ColliderContactTerm(ColliderContactTerm&&) noexcept = default;
ColliderContactTerm& ColliderContactTerm::operator=(ColliderContactTerm&&) noexcept = default;
ColliderContactTerm::~ColliderContactTerm() = default;

void ColliderContactTerm::begin_step(const HandleMatrix& Z, double time_step) {
  Impl& s = *impl_;
  s.start = s.positions(Z);
  s.start_pose = s.pose;
  s.eps = s.contact.friction > 0 ? s.contact.slip_velocity * time_step : 0;
  const long N = s.samples.size();
  s.lagged_normal.setZero(N);
  s.tangents.assign(size_t(N), Eigen::Matrix<double, 3, 2>::Zero());
  s.touched.setZero(N, 3);
  for (long i = 0; i < N; ++i) {
    const Eigen::Vector3d q = s.to_own(s.start.row(i).transpose());
    const Impl::Nearest n = s.nearest_within(q, s.contact.distance);
    if (!(n.distance > 0 && n.distance < s.contact.distance)) continue;
    s.lagged_normal(i) = -s.contact.stiffness * s.weight * contact::barrier_slope(n.distance, s.contact.distance);
    const Eigen::Vector3d normal = s.pose.linear() * ((q - n.point) / n.distance);
    const Eigen::Vector3d helper = std::abs(normal.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    s.tangents[size_t(i)].col(0) = normal.cross(helper).normalized();
    s.tangents[size_t(i)].col(1) = normal.cross(s.tangents[size_t(i)].col(0));
    s.touched.row(i) = n.point.transpose();
  }
}

void ColliderContactTerm::set_pose(const Eigen::Isometry3d& pose) { impl_->pose = pose; }
const Eigen::Isometry3d& ColliderContactTerm::pose() const { return impl_->pose; }
const std::string& ColliderContactTerm::name() const { return impl_->name; }
const ColliderContact& ColliderContactTerm::settings() const { return impl_->contact; }

bool ColliderContactTerm::rubbing() const { return impl_->eps > 0 && (impl_->lagged_normal.array() > 0).any(); }

double ColliderContactTerm::evaluate(const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian, bool project,
                                     bool friction_bound) const {
  const Impl& s = *impl_;
  const Points X = s.positions(Z);
  std::vector<long> near;
  std::vector<Eigen::Vector3d> grads;
  std::vector<Eigen::Matrix3d> coefs;
  double E = 0;
  for (long i = 0; i < X.rows(); ++i) {
    double e = 0;
    Eigen::Vector3d g;
    Eigen::Matrix3d c;
    const bool active = s.sample_terms(i, X.row(i).transpose(), project, friction_bound, e, g, hessian ? &c : nullptr);
    if (std::isinf(e)) return kInf;
    if (!active) continue;
    E += e;
    near.push_back(i);
    grads.push_back(g);
    if (hessian) coefs.push_back(c);
  }
  if ((gradient || hessian) && !near.empty()) {
    MatrixX A(s.samples.a.rows(), long(near.size()));
    for (size_t j = 0; j < near.size(); ++j) A.col(long(j)) = s.samples.a.col(near[j]);
    contact::add_sample_terms(A, grads, coefs, gradient, hessian);
  }
  return E;
}

double ColliderContactTerm::max_step(const HandleMatrix& Z, const HandleMatrix& D) const {
  const Impl& s = *impl_;
  const Points X = s.positions(Z);
  const Points dX = contact::sample_moves(s.a_transposed, D);
  const Eigen::Matrix3d Rt = s.pose.linear().transpose();
  double alpha = 1;
  std::vector<int> tri;
  for (long i = 0; i < X.rows(); ++i) {
    const Eigen::Vector3d q0 = s.to_own(X.row(i).transpose()), dq = Rt * dX.row(i).transpose();
    if (dq.squaredNorm() == 0) continue;
    s.candidates(q0.cwiseMin(q0 + alpha * dq), q0.cwiseMax(q0 + alpha * dq), s.contact.distance, tri);
    if (tri.empty()) continue;
    const double d0 = s.nearest(q0, tri).distance;
    if (!(d0 > 0)) return 0;
    alpha = std::min(alpha, alpha * s.advance(q0, alpha * dq, tri, contact::floor_gap(d0, s.contact.distance)));
  }
  return alpha;
}

double ColliderContactTerm::max_pose_fraction(const HandleMatrix& Z, const Eigen::Isometry3d& target) const {
  const Impl& s = *impl_;
  const Points X = s.positions(Z);
  // the sample's path in the collider's frame is a curve when the collider turns: chords of at
  // most 0.005 rad of turn each (off the arc by r 3e-6 at most), advanced one after another
  const double turn = Eigen::AngleAxisd(s.pose.linear().transpose() * target.linear()).angle();
  const int pieces = std::clamp(int(std::ceil(turn / 0.005)), 1, 400);
  std::vector<Eigen::Isometry3d> inverse(size_t(pieces) + 1);
  for (int k = 0; k <= pieces; ++k) inverse[size_t(k)] = interpolate_pose(s.pose, target, double(k) / pieces).inverse();
  double fraction = 1;
  std::vector<int> tri;
  for (long i = 0; i < X.rows(); ++i) {
    const Eigen::Vector3d x = X.row(i).transpose();
    Eigen::Vector3d a = inverse[0] * x, b = a;
    for (int k = 1; k <= pieces; ++k) {
      const Eigen::Vector3d q = inverse[size_t(k)] * x;
      a = a.cwiseMin(q);
      b = b.cwiseMax(q);
    }
    s.candidates(a, b, s.contact.distance, tri);
    if (tri.empty()) continue;
    const Eigen::Vector3d q0 = inverse[0] * x;
    const double d0 = s.nearest(q0, tri).distance;
    if (!(d0 > 0)) return 0;
    for (int k = 0; k < pieces; ++k) {
      const double s0 = double(k) / pieces;
      if (s0 >= fraction) break;
      const Eigen::Vector3d qa = inverse[size_t(k)] * x, qb = inverse[size_t(k) + 1] * x;
      const double t = s.advance(qa, qb - qa, tri, contact::floor_gap(d0, s.contact.distance));
      if (t < 1) {
        fraction = std::min(fraction, s0 + t / pieces);
        break;
      }
    }
  }
  return fraction;
}

Eigen::Vector3d ColliderContactTerm::force(const HandleMatrix& Z) const {
  const Impl& s = *impl_;
  const Points X = s.positions(Z);
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  for (long i = 0; i < X.rows(); ++i) {
    double e = 0;
    Eigen::Vector3d g;
    if (s.sample_terms(i, X.row(i).transpose(), true, false, e, g, nullptr)) total -= g;
  }
  return total;
}

double ColliderContactTerm::lowest_gap(const HandleMatrix& Z) const {
  const Impl& s = *impl_;
  const Points X = s.positions(Z);
  // the distance within a search radius of a tenth of the collider's size: beyond it the gap is
  // reported as that radius (nothing is near)
  const double radius = std::max(s.contact.distance, 0.1 * (s.hi - s.lo).norm());
  double lowest = radius;
  for (long i = 0; i < X.rows(); ++i)
    lowest = std::min(lowest, s.nearest_within(s.to_own(X.row(i).transpose()), radius).distance);
  return lowest;
}

Eigen::Isometry3d interpolate_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s) {
  const Eigen::Quaterniond qa(a.linear()), qb(b.linear());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = qa.slerp(s, qb).toRotationMatrix();
  out.translation() = (1 - s) * a.translation() + s * b.translation();
  return out;
}

}  // namespace freeform::sim
