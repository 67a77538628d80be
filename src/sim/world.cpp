// The world (sim/world.hpp): the joint state is every object's handles side by side (3 x sum
// 4 n_b). Each step splits the objects into groups that can touch (their boxes, swept from the
// start to the warm start, within dhat) and minimises each group's objective on its own, the
// others standing still; where two groups' swept boxes then meet, the two are solved again as
// one. Groups that stay apart are the joint minimum (no contact term joins them), and an object
// alone costs what its simulator alone does. A group's Hessian is a block matrix with a part
// per object (eigen/block_cholesky.hpp): each object's own Hessian is its diagonal block, the
// contact's coupling blocks join the objects that touch. The objects' stages
// (Simulator::begin_step ... end_step) do what a single object's step does.
#include "freeform/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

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
  std::unique_ptr<ObjectContactTerm> term;
  NewtonSettings newton;
  int contact_iterations = 0;  ///< the budget of a group whose objects come near each other (the objects' largest)
  // a solver per group of objects solved together, kept across steps while the group stays the
  // same (its factorisation and quasi-Newton pairs are of that group's Hessian)
  std::map<std::vector<long>, NewtonSolver> solvers;
  std::map<std::pair<long, long>, double> pair_friction;  // set_friction's, kept over add_object's new term
  std::function<void()> observer;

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
  long handles_of(long b) const { return objects[size_t(b)]->state().cols(); }

  /// The groups of objects joined by `pairs` (connected components, each in increasing order),
  /// the groups `start` merged into them.
  std::vector<std::vector<long>> components(const std::vector<std::pair<long, long>>& pairs,
                                            const std::vector<std::vector<long>>& start = {}) const {
    std::vector<long> root(objects.size());
    for (size_t b = 0; b < root.size(); ++b) root[b] = long(b);
    const auto find = [&](long b) {
      while (root[size_t(b)] != b) b = root[size_t(b)] = root[size_t(root[size_t(b)])];
      return b;
    };
    const auto join = [&](long a, long b) {
      a = find(a), b = find(b);
      if (a != b) root[size_t(std::max(a, b))] = std::min(a, b);
    };
    for (const auto& [a, b] : pairs) join(a, b);
    for (const auto& g : start)
      for (long b : g) join(g.front(), b);
    std::map<long, std::vector<long>> by_root;
    for (long b = 0; b < long(objects.size()); ++b) by_root[find(b)].push_back(b);
    std::vector<std::vector<long>> out;
    for (auto& [r, g] : by_root) out.push_back(std::move(g));
    return out;
  }

  /// Newton on a group's objective in pieces of kStiffenEvery iterations, the contact stiffened
  /// between them where a gap fell below a tenth of dhat (IPC updates kappa within the solve, Li
  /// et al. 2020 section 4.3): a stiff reduced body taking an impact on one vertex pushes it to
  /// the touching distance, where the barrier at the step's stiffness cannot hold it, and Newton
  /// then crawls along the collision detection's floor until its budget ends.
  StepReport stiffening_minimise(NewtonSolver& solver, const NewtonObjective& f, HandleMatrix& Z, bool near,
                                 double tolerance, bool reuse) {
    constexpr int kStiffenEvery = 10;
    if (!near) return solver.minimise(f, Z, tolerance, reuse);  // an object nothing nears: as its simulator steps
    const int budget = contact_iterations;
    StepReport total;
    for (int used = 0; used < budget;) {
      const int piece = std::min(kStiffenEvery, budget - used);
      const StepReport r = solver.minimise(f, Z, tolerance, reuse || used > 0, piece);
      add_round(total, r, used == 0);
      used += r.iterations;
      if (r.converged || r.iterations < piece) break;  // done, or failed otherwise
      if (term->stiffen(full_state(Z))) solver.forget_factor();
    }
    if (!total.converged && total.iterations >= budget)
      total.message = not_converged_message(budget, total.gradient_norm, total.initial_gradient_norm, "solver.contact_iterations");
    return total;
  }

  // the group being solved: its objects, their first columns in its state, and the joint state
  // of the whole world with the group's columns replaced by the group state being evaluated
  std::vector<long> members, member_offsets;
  HandleMatrix world_state;

  HandleMatrix group_state(const HandleMatrix& Z) const {
    HandleMatrix Zg(3, member_offsets.back());
    for (size_t k = 0; k < members.size(); ++k)
      Zg.middleCols(member_offsets[k], handles_of(members[k])) = Z.middleCols(offsets[size_t(members[k])], handles_of(members[k]));
    return Zg;
  }
  const HandleMatrix& full_state(const HandleMatrix& Zg) {
    for (size_t k = 0; k < members.size(); ++k)
      world_state.middleCols(offsets[size_t(members[k])], handles_of(members[k])) = Zg.middleCols(member_offsets[k], handles_of(members[k]));
    return world_state;
  }

  /// The objective of the group `members` (every object's own objective `parts`, and the
  /// contact of its pairs, with the other objects standing at `world_state`), over the group's
  /// handles side by side. The contact is evaluated whenever the world has other objects, so that
  /// no iterate of an object alone crosses one standing still (CCD), even an iterate of a solve
  /// a merge then discards. `near`: the group's objects come near each other (or another's).
  NewtonObjective group_objective(const std::vector<NewtonObjective>& parts, bool near) {
    const bool touching = objects.size() > 1;
    const long cols = member_offsets.back();
    std::vector<std::vector<long>> coordinates;  // per member: the Hessian's coordinates of its handles
    for (size_t k = 0; k < members.size(); ++k) {
      std::vector<long> c;
      for (long r = 0; r < 3; ++r)
        for (long j = 0; j < handles_of(members[k]); ++j) c.push_back(r * cols + member_offsets[k] + j);
      coordinates.push_back(std::move(c));
    }
    const auto own = [this, &parts](size_t k) -> const NewtonObjective& { return parts[size_t(members[k])]; };
    NewtonObjective f;
    f.value = [this, own, touching](const HandleMatrix& Zg, HandleMatrix* gradient) {
      double E = 0;
      if (touching) {
        HandleMatrix G;
        if (gradient) G.setZero(3, columns);
        E = term->evaluate(full_state(Zg), gradient ? &G : nullptr, nullptr);
        if (std::isinf(E)) return E;
        if (gradient) *gradient = group_state(G);
      } else if (gradient) {
        gradient->setZero();
      }
      for (size_t k = 0; k < members.size(); ++k) {
        const long n4 = handles_of(members[k]);
        HandleMatrix g;
        if (gradient) g.setZero(3, n4);
        E += own(k).value(Zg.middleCols(member_offsets[k], n4), gradient ? &g : nullptr);
        if (gradient) gradient->middleCols(member_offsets[k], n4) += g;
      }
      return E;
    };
    f.hessian = [this, own, touching, coordinates](const HandleMatrix& Zg, eigen::BlockSparseMatrix& H, const HessianRequest& r) {
      H = eigen::BlockSparseMatrix(coordinates);
      for (size_t k = 0; k < members.size(); ++k) {
        eigen::BlockSparseMatrix one;
        own(k).hessian(Zg.middleCols(member_offsets[k], handles_of(members[k])), one, r);
        H.diagonal(long(k)) = std::move(one.diagonal(0));
      }
      if (touching) term->evaluate(full_state(Zg), nullptr, &H, r.friction_bound);
    };
    f.largest_move = [this, own](const HandleMatrix& D) {
      double move = 0;
      for (size_t k = 0; k < members.size(); ++k)
        move = std::max(move, own(k).largest_move(D.middleCols(member_offsets[k], handles_of(members[k]))));
      return move;
    };
    f.max_step = [this, own, touching](const HandleMatrix& Zg, const HandleMatrix& D) {
      double alpha = 1;
      if (touching) {
        HandleMatrix Dw = HandleMatrix::Zero(3, columns);
        for (size_t k = 0; k < members.size(); ++k)
          Dw.middleCols(offsets[size_t(members[k])], handles_of(members[k])) = D.middleCols(member_offsets[k], handles_of(members[k]));
        alpha = term->max_step(full_state(Zg), Dw);
        if (alpha < 1) logger()->debug("world: contact between objects allows {:.3g} of the step", alpha);
      }
      for (size_t k = 0; k < members.size(); ++k)
        if (own(k).max_step) {
          const long n4 = handles_of(members[k]);
          const double a = own(k).max_step(Zg.middleCols(member_offsets[k], n4), D.middleCols(member_offsets[k], n4));
          if (a < alpha) logger()->debug("world: object {}'s own contact allows {:.3g} of the step", members[k], a);
          alpha = std::min(alpha, a);
        }
      return alpha;
    };
    if (observer)
      f.moved = [this](const HandleMatrix& Zg) {
        for (size_t k = 0; k < members.size(); ++k)
          objects[size_t(members[k])]->step_state() = Zg.middleCols(member_offsets[k], handles_of(members[k]));
        observer();
      };
    f.in_contact = near;
    f.friction = touching && term->rubbing();
    for (size_t k = 0; k < members.size(); ++k) {
      f.in_contact = f.in_contact || own(k).in_contact;
      f.friction = f.friction || own(k).friction;
    }
    f.fixed.assign(size_t(3 * cols), 0);
    for (size_t k = 0; k < members.size(); ++k) {
      const long n4 = handles_of(members[k]);
      for (int r = 0; r < 3; ++r)
        for (long c = 0; c < n4; ++c) f.fixed[size_t(r * cols + member_offsets[k] + c)] = own(k).fixed[size_t(r * n4 + c)];
    }
    return f;
  }

  /// Solves the group `group` from the objects' step states, the others standing at theirs, and
  /// leaves its answer in its objects' step states.
  StepReport solve_group(const std::vector<long>& group, const std::vector<NewtonObjective>& parts, bool near, bool reuse) {
    members = group;
    member_offsets.assign(1, 0);
    for (long b : group) member_offsets.push_back(member_offsets.back() + handles_of(b));
    world_state = joint_step_state();
    double tolerance = std::numeric_limits<double>::infinity();
    for (long b : group) tolerance = std::min(tolerance, objects[size_t(b)]->step_tolerance());
    term->set_moving(group, world_state);
    HandleMatrix Zg = group_state(world_state);
    const NewtonObjective f = group_objective(parts, near);
    const auto solver = solvers.try_emplace(group, newton).first;
    const StepReport r = stiffening_minimise(solver->second, f, Zg, near, tolerance, reuse);
    term->set_moving({}, world_state);
    for (size_t k = 0; k < group.size(); ++k)
      objects[size_t(group[k])]->step_state() = Zg.middleCols(member_offsets[k], handles_of(group[k]));
    return r;
  }

  /// One solve of every object (a collider round): the groups that can touch, each on its own;
  /// then, where two groups came near each other on the way, the two solved again as one.
  StepReport solve(const HandleMatrix& Z0, std::vector<std::vector<long>>& groups, const std::vector<NewtonObjective>& parts,
                   bool reuse) {
    const HandleMatrix start = joint_step_state();
    // an object alone that nothing nears needs no stiffening
    std::vector<char> near(objects.size(), 0);
    if (objects.size() > 1)
      for (const auto& [a, b] : term->near_pairs(Z0, start)) near[size_t(a)] = near[size_t(b)] = 1;
    if (logger()->should_log(spdlog::level::debug)) {
      std::string sizes;
      for (const auto& g : groups) sizes += " " + std::to_string(g.size());
      logger()->debug("world: groups of{} objects", sizes);
    }
    std::vector<StepReport> reports(groups.size());
    std::vector<char> solved(groups.size(), 0);
    StepReport total;  // counts the solves a merge discarded too: they were work
    total.converged = true;
    for (;;) {
      for (size_t g = 0; g < groups.size(); ++g)
        if (!solved[g]) {
          reports[g] = solve_group(groups[g], parts, groups[g].size() > 1 || near[size_t(groups[g][0])], reuse);
          solved[g] = 1;
        }
      // groups apart along the whole step are the joint solution: no contact term joins them
      const std::vector<std::vector<long>> joined = components(term->near_pairs(Z0, joint_step_state()), groups);
      if (joined.size() == groups.size()) break;
      logger()->debug("world: {} groups came near each other on the way; solved again as {}", groups.size(), joined.size());
      std::vector<StepReport> kept;
      std::vector<char> done;
      for (size_t g = 0; g < groups.size(); ++g)
        if (std::find(joined.begin(), joined.end(), groups[g]) == joined.end()) {
          total.iterations += reports[g].iterations;
          total.factorizations += reports[g].factorizations;
        }
      for (const auto& g : joined) {
        const auto same = std::find(groups.begin(), groups.end(), g);
        done.push_back(same != groups.end());
        kept.push_back(same != groups.end() ? reports[size_t(same - groups.begin())] : StepReport{});
        if (same == groups.end())  // solved again from the step's start: two groups' answers may cross
          for (long b : g) objects[size_t(b)]->step_state() = start.middleCols(offsets[size_t(b)], handles_of(b));
      }
      groups = joined;
      reports = std::move(kept);
      solved = std::move(done);
    }
    double g2 = 0, g02 = 0;
    for (size_t g = 0; g < groups.size(); ++g) {
      const StepReport& r = reports[g];
      total.iterations += r.iterations;
      total.factorizations += r.factorizations;
      total.watchdog_steps += r.watchdog_steps;
      total.watchdog_accepted += r.watchdog_accepted;
      total.energy += r.energy;
      g2 += r.gradient_norm * r.gradient_norm;
      g02 += r.initial_gradient_norm * r.initial_gradient_norm;
      if (!r.converged && total.converged) {
        total.converged = false;
        total.message = names(groups[g]) + ": " + r.message;
      }
    }
    total.gradient_norm = std::sqrt(g2);
    total.initial_gradient_norm = std::sqrt(g02);
    if (groups.size() == 1) total.energy_history = reports[0].energy_history;
    return total;
  }

  std::string names(const std::vector<long>& group) const {
    std::string out;
    for (long b : group) out += (out.empty() ? "" : ", ") + bodies[size_t(b)].name;
    return out;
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
  for (const auto& [pair, mu] : w.pair_friction) term->set_friction(pair.first, pair.second, mu);
  w.bodies = std::move(bodies);
  w.objects.push_back(&simulator);
  w.offsets.push_back(w.columns);
  w.columns = columns;

  w.term = std::move(term);
  // one setting for every group's solver: the largest iteration budget of the objects', the first's others
  w.newton.max_iterations = 0;
  for (const Simulator* s : w.objects) {
    w.newton.max_iterations = std::max(w.newton.max_iterations, s->options().solver.max_iterations);
    w.contact_iterations = std::max(w.contact_iterations, s->options().solver.contact_iterations);
  }
  w.newton.quasi_newton_pairs = w.objects[0]->options().solver.quasi_newton_pairs;
  w.newton.watchdog = w.objects[0]->options().solver.watchdog;
  w.solvers.clear();
  return int(w.objects.size()) - 1;
}

void World::set_iteration_observer(std::function<void()> observer) { impl_->observer = std::move(observer); }

void World::set_friction(long a, long b, double mu) {
  Impl& w = *impl_;
  require(a >= 0 && b >= 0 && a < objects() && b < objects() && a != b,
          "world friction: objects " + std::to_string(a) + " and " + std::to_string(b) + " are not two objects of the world");
  w.term->set_friction(a, b, mu);
  w.pair_friction[{std::min(a, b), std::max(a, b)}] = mu;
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
  // the objects that can touch in this step, by the motion from the start to the warm start
  // even where that start is not taken (it crosses another object: they are about to touch);
  // the solve joins more where they come nearer (Impl::solve)
  std::vector<std::vector<long>> groups = w.components(w.term->near_pairs(Z0, warm));
  const bool alone = w.objects.size() == 1;
  const bool reuse = w.objects[0]->options().solver.reuse_hessian;
  StepReport total;
  for (int round = 0;; ++round) {
    bool reached = true;
    for (Simulator* s : w.objects) reached = s->move_colliders(round, alone) && reached;
    std::vector<NewtonObjective> parts;
    for (Simulator* s : w.objects) parts.push_back(s->step_objective());
    const StepReport r = w.solve(Z0, groups, parts, reuse);
    add_round(total, r, round == 0);
    if (reached || !r.converged) break;
    if (round == kColliderRounds) {
      total.converged = false;
      total.message = "a collider could not reach its pose in " + std::to_string(kColliderRounds) +
                      " increments: an object is pinned against it; slow the collider or free the object";
      break;
    }
  }
  // solvers of groups that no longer exist hold factorisations of nothing
  for (auto it = w.solvers.begin(); it != w.solvers.end();)
    it = std::find(groups.begin(), groups.end(), it->first) == groups.end() ? w.solvers.erase(it) : std::next(it);
  total.elastic_energy = total.kinetic_energy = 0;
  for (Simulator* s : w.objects) {
    const StepReport ended = s->end_step(StepReport{});
    total.kinetic_energy += ended.kinetic_energy;
    total.elastic_energy += ended.elastic_energy;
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
