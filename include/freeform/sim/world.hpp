#pragma once
// Several objects that touch each other: their implicit Euler steps minimise the sum of every
// object's own objective (elastic, inertia, loads, boundary conditions, ground, colliders) and
// the contact between them (terms/object_contact_term.hpp), whose Hessian couples the handles of
// objects in contact. The objects that can touch in a step are solved together as a group, one
// Newton solve over their handles, and groups apart on their own (world.cpp says why that is
// the joint minimum).
// Each object keeps its own frame (gravity, ground and colliders are set on its simulator as
// for one object); the world places it by a rigid placement, and contact is computed in the
// world frame.
#include <Eigen/Geometry>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "freeform/geometry/triangle_mesh.hpp"
#include "freeform/sim/simulator.hpp"

namespace freeform::sim {

/// Contact between the objects of a world. Zero settings are automatic per object, as for the
/// ground (Simulator::set_ground): dhat 1e-3 of its size, a stiffness at which a tenth of its
/// vertices carry its weight at half that distance, slip velocity 1e-5 of its size per second;
/// a pair takes the smaller distance and slip velocity and the larger stiffness.
struct WorldContact {
  double distance = 0;       ///< dhat (m)
  double stiffness = 0;      ///< kappa per object (N/m over all its vertices together)
  double friction = 0;       ///< Coulomb mu between every pair of objects (World::set_friction: one pair's)
  double slip_velocity = 0;  ///< v_slip (m/s)
};

class World {
public:
  explicit World(const WorldContact& contact = {});
  ~World();
  World(World&&) noexcept;

  /// Adds a dynamic simulator (not owned: it must outlive the world and be stepped only
  /// through it), placed in the world by `placement` (object frame -> world), in contact with
  /// the others through `surface` (triangles in its rest frame: the vertices are its contact
  /// points). Throws, naming both objects and the point, when it starts touching or inside
  /// another. Returns its index.
  int add_object(Simulator& simulator, const Eigen::Isometry3d& placement, const geometry::TriangleMesh& surface,
                 const std::string& name);

  /// Coulomb mu between objects a and b (indices of add_object) in place of
  /// WorldContact::friction, from the next step on.
  void set_friction(long a, long b, double mu);

  /// Calls `observer` after every Newton iteration of a step, with every object's step_state()
  /// where that iteration left it (the objects of other groups where their solves left them):
  /// for checks (no two surfaces cross at any iterate) and viewers. Empty: none.
  void set_iteration_observer(std::function<void()> observer);

  /// One implicit Euler step of every object (a Newton solve per group of objects that can
  /// touch; colliders advanced in increments as a single object's are). The report sums the
  /// groups' iterations and factorisations (those of solves a merge discarded too) and the
  /// objects' energies.
  StepReport step();

  long objects() const;
  Simulator& object(long i);
  /// The total force of the other objects on object i (N, world frame).
  Eigen::Vector3d contact_force(long i) const;
  /// The smallest distance between two objects' surfaces (m; searched within a tenth of the
  /// largest object's size, which is returned when nothing is nearer).
  double contact_gap() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freeform::sim
