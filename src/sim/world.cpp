// The world (sim/world.hpp): the joint state is every object's handles side by side (3 x sum
// 4 n_b). The joint Hessian is a block matrix with a part per object (eigen/block_cholesky.hpp):
// each object's own Hessian is its diagonal block, and the contact's coupling blocks join the
// objects that touch, so objects apart cost their own factorisation only. The objects' stages (Simulator::begin_step ...
// end_step) do what a single object's step does; one NewtonSolver minimises their sum.
#include "freeform/sim/world.hpp"

#include <cmath>
#include <limits>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/sim/newton_solver.hpp"
#include "freeform/sim/terms/object_contact_term.hpp"

namespace freeform::sim {

struct World::Impl {
  WorldContact contact;
  std::vector<Simulator*> objects;
  std::vector<ContactBody> bodies;
  std::vector<long> offsets;  // first column of each object's handles in the joint state
  long columns = 0;
  // per object: the joint Hessian's coordinates r * columns + offset + c of its handles Z(r, c),
  // in the order of its own Hessian (r * 4n + c): the joint Hessian's blocks
  std::vector<std::vector<long>> part_coordinates;
  std::unique_ptr<ObjectContactTerm> term;
  NewtonSolver newton;

  HandleMatrix joint_state() const {
    HandleMatrix Z(3, columns);
    for (size_t b = 0; b < objects.size(); ++b) Z.middleCols(offsets[b], objects[b]->state().cols()) = objects[b]->state();
    return Z;
  }
  HandleMatrix joint_step_state() const {
    HandleMatrix Z(3, columns);
    for (size_t b = 0; b < objects.size(); ++b) Z.middleCols(offsets[b], objects[b]->step_state().cols()) = objects[b]->step_state();
    return Z;
  }
  void scatter(const HandleMatrix& Z) {
    for (size_t b = 0; b < objects.size(); ++b) objects[b]->step_state() = Z.middleCols(offsets[b], objects[b]->step_state().cols());
  }

  /// Newton on the joint objective in pieces of kStiffenEvery iterations, the contact stiffened
  /// between them where a gap fell below a tenth of dhat (IPC updates kappa within the solve, Li
  /// et al. 2020 section 4.3): a stiff reduced body taking an impact on one vertex pushes it to
  /// the touching distance, where the barrier at the step's stiffness cannot hold it, and Newton
  /// then crawls along the collision detection's floor until its budget ends.
  StepReport stiffening_minimise(const NewtonObjective& f, HandleMatrix& Z, double tolerance, bool reuse) {
    constexpr int kStiffenEvery = 10;
    const int budget = newton.settings().max_iterations;
    if (objects.size() == 1) return newton.minimise(f, Z, tolerance, reuse);  // nothing to touch: as the simulator alone
    StepReport total;
    for (int used = 0; used < budget;) {
      const int piece = std::min(kStiffenEvery, budget - used);
      const StepReport r = newton.minimise(f, Z, tolerance, reuse || used > 0, piece);
      add_round(total, r, used == 0);
      used += r.iterations;
      if (r.converged || r.iterations < piece) break;  // done, or failed otherwise
      if (term->stiffen(Z)) newton.forget_factor();
    }
    if (!total.converged && total.iterations >= budget)
      total.message = not_converged_message(budget, total.gradient_norm, total.initial_gradient_norm);
    return total;
  }

  /// The joint objective of every object's own objective `parts` and the contact.
  NewtonObjective joint(std::vector<NewtonObjective> parts) {
    NewtonObjective f;
    auto shared = std::make_shared<std::vector<NewtonObjective>>(std::move(parts));
    f.value = [this, shared](const HandleMatrix& Z, HandleMatrix* gradient) {
      double E = term->evaluate(Z, gradient ? (gradient->setZero(), gradient) : nullptr, nullptr);
      if (std::isinf(E)) return E;
      for (size_t b = 0; b < shared->size(); ++b) {
        const long n4 = objects[b]->state().cols();
        HandleMatrix g;
        if (gradient) g.setZero(3, n4);
        E += (*shared)[b].value(Z.middleCols(offsets[b], n4), gradient ? &g : nullptr);
        if (gradient) gradient->middleCols(offsets[b], n4) += g;
      }
      return E;
    };
    f.hessian = [this, shared](const HandleMatrix& Z, eigen::BlockSparseMatrix& H, bool project, bool model) {
      H = eigen::BlockSparseMatrix(part_coordinates);
      for (size_t b = 0; b < shared->size(); ++b) {
        eigen::BlockSparseMatrix own;
        (*shared)[b].hessian(Z.middleCols(offsets[b], objects[b]->state().cols()), own, project, model);
        H.diagonal(long(b)) = std::move(own.diagonal(0));
      }
      term->evaluate(Z, nullptr, &H);
    };
    f.largest_move = [this, shared](const HandleMatrix& D) {
      double move = 0;
      for (size_t b = 0; b < shared->size(); ++b)
        move = std::max(move, (*shared)[b].largest_move(D.middleCols(offsets[b], objects[b]->state().cols())));
      return move;
    };
    f.max_step = [this, shared](const HandleMatrix& Z, const HandleMatrix& D) {
      const double between = term->max_step(Z, D);
      double alpha = between;
      for (size_t b = 0; b < shared->size(); ++b)
        if ((*shared)[b].max_step) {
          const long n4 = objects[b]->state().cols();
          const double own = (*shared)[b].max_step(Z.middleCols(offsets[b], n4), D.middleCols(offsets[b], n4));
          if (own < alpha) logger()->debug("world: object {}'s own contact allows {:.3g} of the step", b, own);
          alpha = std::min(alpha, own);
        }
      if (between < 1) logger()->debug("world: contact between objects allows {:.3g} of the step", between);
      return alpha;
    };
    f.fixed.assign(size_t(3 * columns), 0);
    for (size_t b = 0; b < shared->size(); ++b) {
      const long n4 = objects[b]->state().cols();
      for (int r = 0; r < 3; ++r)
        for (long c = 0; c < n4; ++c) f.fixed[size_t(r * columns + offsets[b] + c)] = (*shared)[b].fixed[size_t(r * n4 + c)];
    }
    return f;
  }
};

World::World(const WorldContact& contact) : impl_(std::make_unique<Impl>()) {
  require(contact.distance >= 0 && contact.stiffness >= 0 && contact.friction >= 0 && contact.slip_velocity >= 0 &&
              std::isfinite(contact.distance + contact.stiffness + contact.friction + contact.slip_velocity),
          "world contact settings must be finite and >= 0");
  impl_->contact = contact;
}
World::~World() = default;
World::World(World&&) noexcept = default;

int World::add_object(Simulator& simulator, const Eigen::Isometry3d& placement, const geometry::TriangleMesh& surface,
                      const std::string& name) {
  Impl& w = *impl_;
  require(!simulator.options().is_static, name + ": a world steps dynamic simulators (static solves touch nothing else)");
  require(surface.F.rows() > 0 && surface.V.allFinite(), name + ": its contact surface has no triangles (or non-finite vertices)");
  for (const Simulator* s : w.objects) require(s != &simulator, name + ": the simulator is in the world already");
  const SimulatorOptions& options = simulator.options();
  ContactBody body;
  body.vertices = simulator.skin(Points(surface.V));
  body.faces = surface.F;
  body.placement = placement;
  body.offset = w.columns;
  body.name = name;
  body.closed = geometry::is_closed_surface(surface);
  const double L = simulator.length();
  body.distance = w.contact.distance > 0 ? w.contact.distance : 1e-3 * L;
  // as the ground's automatic stiffness (simulator.cpp), over this object's vertices
  const double kappa = w.contact.stiffness > 0 ? w.contact.stiffness
                                               : simulator.mass() * std::max(options.gravity.norm(), 9.81) /
                                                     (0.1 * (std::log(2.0) + 0.5) * body.distance);
  body.stiffness = kappa / double(surface.V.rows());
  body.slip_velocity = w.contact.slip_velocity > 0 ? w.contact.slip_velocity : 1e-5 * L;
  std::vector<ContactBody> bodies = w.bodies;
  bodies.push_back(body);
  const long columns = w.columns + simulator.state().cols();
  HandleMatrix Z(3, columns);
  Z << w.joint_state(), simulator.state();
  auto term = std::make_unique<ObjectContactTerm>(bodies, w.contact.friction, Z);  // throws when it starts touching
  w.bodies = std::move(bodies);
  w.objects.push_back(&simulator);
  w.offsets.push_back(w.columns);
  w.columns = columns;
  w.part_coordinates.clear();
  for (size_t b = 0; b < w.objects.size(); ++b) {
    std::vector<long> coordinates;
    const long n4 = w.objects[b]->state().cols();
    for (long r = 0; r < 3; ++r)
      for (long c = 0; c < n4; ++c) coordinates.push_back(r * columns + w.offsets[b] + c);
    w.part_coordinates.push_back(std::move(coordinates));
  }
  w.term = std::move(term);
  // one solver for all: the largest iteration budget of the objects' settings, the first's others
  NewtonSettings newton;
  newton.max_iterations = 0;
  for (const Simulator* s : w.objects) newton.max_iterations = std::max(newton.max_iterations, s->options().solver.max_iterations);
  newton.quasi_newton_pairs = w.objects[0]->options().solver.quasi_newton_pairs;
  newton.watchdog = w.objects[0]->options().solver.watchdog;
  w.newton = NewtonSolver(newton);
  return int(w.objects.size()) - 1;
}

StepReport World::step() {
  Impl& w = *impl_;
  require(!w.objects.empty(), "the world has no objects");
  const double h = w.objects[0]->options().time_step;
  for (const Simulator* s : w.objects)
    require(std::abs(s->options().time_step - h) <= 1e-12 * h, "the world's objects must share one time step");
  const HandleMatrix Z0 = w.joint_state();
  for (Simulator* s : w.objects) s->begin_step();
  // the warm starts together: not across another object's surface
  const HandleMatrix warm = w.joint_step_state();
  if (w.term->max_step(Z0, warm - Z0) < 1) w.scatter(Z0);
  w.term->begin_step(Z0, h);
  const bool alone = w.objects.size() == 1;
  double tolerance = std::numeric_limits<double>::infinity();
  for (const Simulator* s : w.objects) tolerance = std::min(tolerance, s->step_tolerance());
  const bool reuse = w.objects[0]->options().solver.reuse_hessian;
  StepReport total;
  for (int round = 0;; ++round) {
    bool reached = true;
    for (Simulator* s : w.objects) reached = s->move_colliders(round, alone) && reached;
    std::vector<NewtonObjective> parts;
    for (Simulator* s : w.objects) parts.push_back(s->step_objective());
    const NewtonObjective f = w.joint(std::move(parts));
    HandleMatrix Z = w.joint_step_state();
    const StepReport r = w.stiffening_minimise(f, Z, tolerance, reuse);
    w.scatter(Z);
    add_round(total, r, round == 0);
    if (reached || !r.converged) break;
    if (round == kColliderRounds) {
      total.converged = false;
      total.message = "a collider could not reach its pose in " + std::to_string(kColliderRounds) +
                      " increments: an object is pinned against it; slow the collider or free the object";
      break;
    }
  }
  total.elastic_energy = total.kinetic_energy = 0;
  for (Simulator* s : w.objects) {
    total.kinetic_energy += s->end_step(StepReport{}).kinetic_energy;
    total.elastic_energy += s->elastic_energy();
  }
  return total;
}

long World::objects() const { return long(impl_->objects.size()); }
Simulator& World::object(long i) {
  require(i >= 0 && i < objects(), "world: no object " + std::to_string(i));
  return *impl_->objects[size_t(i)];
}
Eigen::Vector3d World::contact_force(long i) const {
  require(i >= 0 && i < objects(), "world: no object " + std::to_string(i));
  return impl_->term->force_on(i, impl_->joint_state());
}
double World::contact_gap() const {
  return impl_->term ? impl_->term->lowest_gap(impl_->joint_state()) : std::numeric_limits<double>::infinity();
}

}  // namespace freeform::sim
