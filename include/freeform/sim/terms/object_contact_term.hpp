#pragma once
// Contact between deformable objects: incremental potential contact (IPC; Li et al. 2020) on
// the distances between one object's skinned surface vertices and another's skinned surface
// triangles, all in the world frame. Object b's vertex i sits at x_i = P_b (X_i + Z_b a_i) (P_b
// its placement, Z_b its handles), so the distance d = |x_i - c| to the closest point c =
// sum_k beta_k v_k of a triangle of object b' has the gradients
//   dd/dZ_b = R_b^T n a_i^T,  dd/dZ_b' = -R_b'^T n (sum_k beta_k a_vk)^T,   n = (x_i - c) / d
// (the closest point moves with the triangle's vertices, and its own derivative is orthogonal
// to n). Per vertex and other object, the nearest triangle within dhat contributes
//   kappa b(d) + mu lambda f0(|T^T ((x_i - x_i^0) - (c - c^0))|),
// with b, f0 of contact_barrier.hpp; the normal force lambda = -kappa b'(d), the tangent frame T,
// the triangle and beta are lagged to the start of the step, so friction acts on the relative
// slip of the two surfaces (edge pairs likewise, at their closest points' lagged parameters;
// mu per pair of objects). The Hessian is the Gauss-Newton part kappa b'' n n^T (positive
// semi-definite; the distance's own curvature is left out) and IPC's friction Hessian, mapped to
// the handles of both objects (the coupling blocks of a group's Hessian). Edges of two objects
// whose closest points are inside both add kappa b(d) on their distance, and friction. A
// pair of objects whose gap falls below a tenth of dhat has its kappa raised (stiffen(): IPC's
// adaptive stiffness), up to 1024 times the automatic one.
//
// Nothing crosses: max_step() bounds every Newton direction by continuous collision detection
// (geometry/conservative_advance.hpp) on each vertex-triangle and edge-edge pair whose swept
// boxes meet, so no distance falls below contact::floor_gap of where it started (a tenth of
// it, never below a thousandth of dhat; docs/simulation.md).
#include <Eigen/Geometry>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "freeform/eigen/block_cholesky.hpp"
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim {

/// One object as contact sees it.
struct ContactBody {
  SkinnedPoints vertices;  ///< the contact surface's vertices (object rest frame), skinned with its handles
  Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor> faces;  ///< triangles over `vertices`
  Eigen::Isometry3d placement = Eigen::Isometry3d::Identity();   ///< object frame -> world
  long offset = 0;         ///< its first handle column in the joint state (3 x sum 4 n_b)
  double stiffness = 0;    ///< kappa of one vertex's contact (N/m)
  double distance = 0;     ///< dhat (m)
  double slip_velocity = 0;  ///< v_slip (m/s)
  bool closed = false;     ///< the surface encloses a volume (for the start's inside check)
  std::string name;
};

class ObjectContactTerm {
public:
  /// Throws, naming both objects and the point, when a vertex of one starts on or inside
  /// another (`Z` the joint state). `friction`: Coulomb mu between every pair (set_friction
  /// changes a pair's).
  ObjectContactTerm(std::vector<ContactBody> bodies, double friction, const HandleMatrix& Z);
  ObjectContactTerm(ObjectContactTerm&&) noexcept;
  ObjectContactTerm& operator=(ObjectContactTerm&&) noexcept;
  ~ObjectContactTerm();

  /// Lags the normal forces, frames, triangles and slip origins to the joint state Z, and
  /// stiffens the pairs closer than a tenth of dhat (time_step > 0).
  void begin_step(const HandleMatrix& Z, double time_step);
  /// Raises the stiffness of every pair of objects whose gap at Z is below a tenth of dhat (by
  /// the ratio of the two, at least 2, at most 1024 in all); true when one changed, so the
  /// objective did.
  bool stiffen(const HandleMatrix& Z);
  /// E(Z) (+infinity when two surfaces touch); adds the gradient (3 x 4N) and the projected
  /// Hessian when given: to body b's diagonal block (its own layout r * 4n_b + c) and to the
  /// coupling block of each pair in contact; friction's curvature from its quadratic upper bound
  /// when `friction_bound` (contact::slip_potential).
  double evaluate(const HandleMatrix& Z, HandleMatrix* gradient, eigen::BlockSparseMatrix* hessian,
                  bool friction_bound = false) const;
  /// A contact of the moving objects (set_moving) lagged at the step's start has friction.
  bool rubbing() const;
  /// The largest fraction (<= 1) of the joint change D from Z that keeps every vertex-triangle
  /// and edge-edge distance above contact::floor_gap of itself.
  double max_step(const HandleMatrix& Z, const HandleMatrix& D) const;
  /// Coulomb mu between bodies a and b from the next begin_step on.
  void set_friction(long a, long b, double mu);
  /// Restricts evaluate, max_step and stiffen to the pairs of objects with at least one in
  /// `moving` (a group the world solves while the others stand still where the joint state Z
  /// has them), and the Hessian to the moving ones: body moving[k] is part k of the matrix given
  /// to evaluate. Empty: every body, body b part b.
  void set_moving(const std::vector<long>& moving, const HandleMatrix& Z);
  /// The pairs of objects (a < b) whose boxes, swept along the straight motion from Z0 to Z1,
  /// come within the pair's dhat: every pair that can touch on the way (and a few that cannot).
  std::vector<std::pair<long, long>> near_pairs(const HandleMatrix& Z0, const HandleMatrix& Z1) const;
  /// The total force of the other objects on object `body` at Z (N, world frame).
  Eigen::Vector3d force_on(long body, const HandleMatrix& Z) const;
  /// The smallest vertex-to-surface distance between two objects at Z (m), searched within a
  /// tenth of the largest object's size (that radius when nothing is nearer).
  double lowest_gap(const HandleMatrix& Z) const;
  long bodies() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freeform::sim
