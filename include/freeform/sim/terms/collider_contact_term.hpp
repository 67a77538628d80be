#pragma once
// Contact with a rigid collider: a triangle surface (open or closed) placed in the object's
// frame by a pose that the scene or the engine moves. Incremental potential contact (IPC; Li et
// al. 2020) on the distances of the object's skinned surface samples x_i = X_i + Z a_i to the
// collider's triangles:
//   E(Z) = kappa sum_i w_i b(d_i) + mu sum_i lambda_i f0(|u_i|),   d_i = min_t dist(x_i, t),
// with b and f0 of contact_barrier.hpp, w_i = 1 / N. lambda_i = -kappa w_i b'(d_i) is lagged to
// the start of the time step with the contact's normal n_i and tangent frame T_i (3 x 2), and
// u_i = T_i^T ((x_i - x_i^start) - (y_i - y_i^start)) is the slip relative to the collider's
// material point y_i that touched x_i at the start, so a moving collider drags what it holds.
// The gradient of d_i is n_i = (x_i - c_i) / d_i (c_i the closest point); its Hessian is
// (I - n_i n_i^T) / d_i at an edge or a vertex and 0 on a face, so a sample's Hessian is
// kappa w_i (b'' n n^T + b' / d (I - n n^T)), whose second part is negative (b' < 0) and is
// dropped when a projected Hessian is asked for.
//
// Nothing crosses: every Newton direction is cut by continuous collision detection
// (max_step), and a moving collider advances only as far as keeps every gap above
// contact::floor_gap of itself (max_pose_fraction); the simulator then lets the object respond and advances again.
// Only sample points against triangles are tested: a collider's sharp edge can reach between
// the object's samples by up to their spacing (docs/simulation.md).
#include <Eigen/Geometry>

#include <memory>
#include <string>
#include <vector>

#include "freeform/geometry/triangle_mesh.hpp"
#include "freeform/sim/reduced_model.hpp"

namespace freeform::sim {

struct ColliderContact {
  double stiffness = 0;      ///< kappa (N/m over all samples together)
  double distance = 0;       ///< dhat (m): gaps below it are pushed apart
  double friction = 0;       ///< mu (0: frictionless)
  double slip_velocity = 0;  ///< v_slip (m/s): slower relative tangential motion counts as sticking
};

class ColliderContactTerm {
public:
  /// `mesh` in the collider's own frame, `pose` maps it into the object's frame. Throws, naming
  /// `name` and the sample's position, when a sample starts on or inside the distance 0.
  ColliderContactTerm(const geometry::TriangleMesh& mesh, const ColliderContact& contact, SkinnedPoints samples,
                      const HandleMatrix& Z, const Eigen::Isometry3d& pose, std::string name);
  ColliderContactTerm(ColliderContactTerm&&) noexcept;
  ColliderContactTerm& operator=(ColliderContactTerm&&) noexcept;
  ~ColliderContactTerm();

  /// Lags the normal forces, frames and slip origins to the state Z and the current pose.
  void begin_step(const HandleMatrix& Z, double time_step);
  void set_pose(const Eigen::Isometry3d& pose);
  const Eigen::Isometry3d& pose() const;

  /// E(Z) (+infinity when a sample touches the collider); adds the gradient and Hessian when
  /// given, the Hessian's negative part dropped when `project`, friction's curvature from its
  /// quadratic upper bound when `friction_bound` (contact::slip_potential).
  double evaluate(const HandleMatrix& Z, HandleMatrix* gradient, MatrixX* hessian, bool project,
                  bool friction_bound = false) const;

  /// The largest fraction (<= 1) of the change D from Z that keeps every sample's distance to
  /// the collider above contact::floor_gap of what it is (along the straight path of each sample,
  /// where the distance to a triangle is convex).
  double max_step(const HandleMatrix& Z, const HandleMatrix& D) const;
  /// The largest fraction (<= 1) of the way from the current pose to `target` (translation
  /// interpolated linearly, rotation by slerp) that keeps every gap at Z above a tenth of itself.
  double max_pose_fraction(const HandleMatrix& Z, const Eigen::Isometry3d& target) const;

  /// The total force of the collider on the object at Z: normal and friction (N, object frame).
  Eigen::Vector3d force(const HandleMatrix& Z) const;
  /// The smallest sample-to-collider distance at Z (m).
  double lowest_gap(const HandleMatrix& Z) const;
  /// A sample touching at the step's start has friction this step.
  bool rubbing() const;
  const std::string& name() const;
  const ColliderContact& settings() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The pose a fraction s of the way from `a` to `b`: translation linear, rotation by slerp.
Eigen::Isometry3d interpolate_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s);

}  // namespace freeform::sim
