// Objects in contact with each other (sim/world.hpp, sim/terms/object_contact_term.hpp) against
// independent answers: a world of one object, and objects apart, step exactly as their
// simulators alone; an object that reaches another during its solve is solved again with it (the
// momentum is conserved); the contact
// gradient against finite differences of its energy; a head-on collision conserves momentum
// (the contact's forces are equal and opposite) and the cubes never overlap; a stack of five
// cubes comes to rest with the ground carrying their weight; objects that start inside each
// other are refused, naming both; cubes meeting edge on edge do not pass through each other;
// the bundled box scene (two splats and two cows dropped into an open box) converges on every
// step and leaves no two surfaces crossing, every object inside the box; a collision in
// millimetres is the one in metres scaled.
#include "test_support.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <memory>
#include <random>

#include "freeform/io/build_config.hpp"
#include "freeform/io/mode_file.hpp"
#include "freeform/io/surface_output.hpp"
#include "freeform/pipeline/build.hpp"
#include "freeform/scene/scene.hpp"
#include "freeform/sim/simulator.hpp"
#include "freeform/sim/terms/object_contact_term.hpp"
#include "freeform/sim/world.hpp"
#include "contact_support.hpp"
#include "surface_intersection.hpp"

using namespace freeform;
using sim::HandleMatrix;

namespace {

using fft::stiff_cube;

constexpr double kSide = 0.5;
constexpr double kPi = 3.14159265358979323846;

/// The cube's contact surface (rest frame): 6 x 6 cells per face.
geometry::TriangleMesh cube_surface() { return io::box_surface({0, 0, 0}, {kSide, kSide, kSide}, 6); }

/// The cube's surface as a contact body of S's handles (columns from `offset` of the joint
/// state), with a wide barrier band (0.05 m) so that faces, edges and corners fall in it.
sim::ContactBody cube_contact_body(sim::Simulator& S, const Eigen::Isometry3d& placement, long offset, const std::string& name) {
  sim::ContactBody b;
  const geometry::TriangleMesh s = cube_surface();
  b.vertices = S.skin(Points(s.V));
  b.faces = s.F;
  b.placement = placement;
  b.offset = offset;
  b.stiffness = 10;
  b.distance = 0.05;
  b.slip_velocity = 0.05;
  b.closed = true;
  b.name = name;
  return b;
}

Eigen::Isometry3d placed_at(const Eigen::Vector3d& t) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = t;
  return p;
}

/// The object's contact surface where handles Z put it (world frame).
geometry::TriangleMesh deformed(const HandleMatrix& Z, const sim::SkinnedPoints& surface, const Eigen::Isometry3d& placement) {
  geometry::TriangleMesh m = cube_surface();
  const Points x = surface.positions(Z);
  for (long v = 0; v < x.rows(); ++v) m.V.row(v) = (placement * Eigen::Vector3d(x.row(v).transpose())).transpose();
  return m;
}
geometry::TriangleMesh deformed(const sim::Simulator& S, const sim::SkinnedPoints& surface, const Eigen::Isometry3d& placement) {
  return deformed(S.state(), surface, placement);
}

/// Counts, after every Newton iteration of the world's steps, the iterates at which two cubes'
/// surfaces cross (CGAL's exact test), and the iterates seen.
struct EveryIterate {
  long seen = 0, crossing = 0;
  void watch(sim::World& world, std::vector<sim::Simulator*> cubes, std::vector<Eigen::Isometry3d> placements) {
    world.set_iteration_observer([this, cubes, placements] {
      ++seen;
      std::vector<geometry::TriangleMesh> surfaces;
      for (size_t c = 0; c < cubes.size(); ++c)
        surfaces.push_back(deformed(cubes[c]->step_state(), cubes[c]->skin(cube_surface().V), placements[c]));
      for (size_t a = 0; a < cubes.size(); ++a)
        for (size_t b = a + 1; b < cubes.size(); ++b) crossing += fft::intersecting_triangle_pairs(surfaces[a], surfaces[b]) > 0;
    });
  }
};

/// The linear momentum of a simulator's object (rest frame): sum_q rho_q V_q (V a_q).
Eigen::Vector3d momentum(const sim::Simulator& S, const modes::ModeSet& ms) {
  const sim::SkinnedPoints q = S.skin(ms.quadrature.points);
  const VectorX rv = ms.materials.density.cwiseProduct(ms.quadrature.volumes);
  return S.velocity() * (q.a * rv);
}

}  // namespace

TEST(World, OneObjectStepsExactlyAsItsSimulatorAlone) {
  // the same cube falling onto the ground with friction, stepped alone and in a world
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.gravity = {0, -9.81, 0};
  o.initial_velocity = {0.3, 0, 0};
  sim::Simulator alone(ms, o), inside(ms, o);
  sim::GroundContact ground;
  ground.offset = -0.01;
  ground.friction = 0.4;
  const Points samples = fft::surface_samples(kSide);
  alone.set_ground(ground, samples);
  inside.set_ground(ground, samples);
  sim::World world;
  world.add_object(inside, Eigen::Isometry3d::Identity(), cube_surface(), "cube");
  for (int k = 0; k < 40; ++k) {
    const auto a = alone.step(), b = world.step();
    ASSERT_TRUE(a.converged && b.converged) << k;
    EXPECT_EQ(a.iterations, b.iterations) << k;
    ASSERT_LT((alone.state() - inside.state()).cwiseAbs().maxCoeff(), 1e-12) << k;
  }
  EXPECT_GT(alone.ground_force().y(), 0);  // it landed
}

TEST(World, ObjectsApartStepExactlyAsEachAlone) {
  // two cubes a metre apart sliding on the ground toward nothing: each is a group of its own, so
  // each steps exactly as its simulator alone (a joint solve would iterate both as long as the
  // slower needs, and end elsewhere within the tolerance)
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.gravity = {0, -9.81, 0};
  sim::GroundContact ground;
  ground.offset = -0.01;
  ground.friction = 0.4;
  const Points samples = fft::surface_samples(kSide);
  std::vector<std::unique_ptr<sim::Simulator>> alone, inside;
  sim::World world;
  for (int i = 0; i < 2; ++i) {
    o.initial_velocity = {i ? -0.3 : 0.5, 0, 0.2};
    for (auto* list : {&alone, &inside}) {
      list->push_back(std::make_unique<sim::Simulator>(ms, o));
      list->back()->set_ground(ground, samples);
    }
    world.add_object(*inside.back(), placed_at({i * (kSide + 1.0), 0, 0}), cube_surface(), "cube " + std::to_string(i));
  }
  for (int k = 0; k < 30; ++k) {
    const auto a = alone[0]->step(), b = alone[1]->step(), w = world.step();
    ASSERT_TRUE(a.converged && b.converged && w.converged) << k;
    EXPECT_EQ(a.iterations + b.iterations, w.iterations) << k;
    for (int i = 0; i < 2; ++i) ASSERT_EQ((alone[size_t(i)]->state() - inside[size_t(i)]->state()).cwiseAbs().maxCoeff(), 0) << k;
  }
}

TEST(World, AnObjectThatReachesAnotherDuringItsSolveIsSolvedAgainWithIt) {
  // a cube at rest 1.5 dhat above another in free flight, gravity on the upper one only: its
  // warm start (where it is) nears nothing, so it is solved alone first, and its fall of g h^2
  // (2.7 mm) in the first step reaches the lower one's barrier. The two are then solved
  // together, and the contact's forces are internal: the total momentum is the upper cube's
  // weight times the time, and the lower cube is pushed down. Solved apart, the lower cube
  // would not move and the upper one's weight would go into the lower one's standing barrier
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.solver.tolerance = 1e-10;
  sim::Simulator lower(ms, o);
  o.gravity = {0, -9.81, 0};
  sim::Simulator upper(ms, o);
  sim::WorldContact contact;
  contact.distance = 1e-3;
  sim::World world(contact);
  world.add_object(lower, Eigen::Isometry3d::Identity(), cube_surface(), "lower cube");
  world.add_object(upper, placed_at({0.1, kSide + 1.5e-3, 0.05}), cube_surface(), "upper cube");
  const double weight = upper.mass() * 9.81, h = o.time_step;
  for (int k = 0; k < 5; ++k) {
    const auto r = world.step();
    ASSERT_TRUE(r.converged) << k << ": " << r.message;
    const Eigen::Vector3d p = momentum(lower, ms) + momentum(upper, ms);
    EXPECT_LT((p - Eigen::Vector3d(0, -weight * h * (k + 1), 0)).norm(), 1e-6 * weight * h * (k + 1)) << "step " << k;
    EXPECT_LT(momentum(lower, ms).y(), 0) << "step " << k;
    ASSERT_GT(world.contact_gap(), 0);
  }
}

TEST(World, ContactGradientMatchesFiniteDifferencesOfItsEnergy) {
  // two cubes 0.02 m apart, one turned, inside a 0.05 m barrier band, friction lagged at the
  // start; a random state near it: faces, edges and vertices of both meet
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.use_modes = 6;
  sim::Simulator A(ms, o), B(ms, o);
  const long n4 = A.state().cols();
  // turned, its lowest corner 0.02 above the lower cube's top face, over it
  Eigen::Isometry3d turned(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.4).normalized()));
  double lowest = 1;
  for (int c = 0; c < 8; ++c) lowest = std::min(lowest, (turned.linear() * Eigen::Vector3d(c & 1, (c >> 1) & 1, (c >> 2) & 1) * kSide).y());
  turned.pretranslate(Eigen::Vector3d(0.05, kSide + 0.02 - lowest, 0.05));
  std::vector<sim::ContactBody> bodies = {cube_contact_body(A, Eigen::Isometry3d::Identity(), 0, "lower"),
                                          cube_contact_body(B, turned, n4, "upper")};
  HandleMatrix Z = HandleMatrix::Zero(3, 2 * n4);
  sim::ObjectContactTerm term(bodies, 0.4, Z);
  term.begin_step(Z, 1.0 / 60);
  std::mt19937 gen(3);
  std::normal_distribution<double> n(0, 0.002);
  for (long k = 0; k < Z.size(); ++k) Z.data()[k] += n(gen);
  HandleMatrix G = HandleMatrix::Zero(3, 2 * n4);
  const double E = term.evaluate(Z, &G, nullptr);
  ASSERT_TRUE(std::isfinite(E));
  ASSERT_GT(G.norm(), 0);
  double worst = 0;
  const double h = 1e-7;
  for (long k = 0; k < Z.size(); ++k) {
    HandleMatrix Zp = Z, Zm = Z;
    Zp.data()[k] += h;
    Zm.data()[k] -= h;
    const double fd = (term.evaluate(Zp, nullptr, nullptr) - term.evaluate(Zm, nullptr, nullptr)) / (2 * h);
    worst = std::max(worst, std::abs(fd - G.data()[k]));
  }
  EXPECT_LT(worst, 1e-5 * G.cwiseAbs().maxCoeff()) << "largest gradient entry " << G.cwiseAbs().maxCoeff();
  // the Hessian given is symmetric positive semi-definite (barrier Gauss-Newton, IPC friction)
  std::vector<std::vector<long>> parts(2);  // the joint layout r * 2n4 + offset + c, per body
  for (long b = 0; b < 2; ++b)
    for (long r = 0; r < 3; ++r)
      for (long c = 0; c < n4; ++c) parts[size_t(b)].push_back(r * 2 * n4 + b * n4 + c);
  eigen::BlockSparseMatrix blocks(parts);
  term.evaluate(Z, nullptr, &blocks);
  ASSERT_EQ(blocks.couplings().size(), 1u);
  const MatrixX H = blocks.to_dense();
  EXPECT_LT((H - H.transpose()).cwiseAbs().maxCoeff(), 1e-9 * H.cwiseAbs().maxCoeff());
  const Eigen::SelfAdjointEigenSolver<MatrixX> eig(H);
  EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-9 * eig.eigenvalues().maxCoeff());
  EXPECT_GT(eig.eigenvalues().maxCoeff(), 0);
}

TEST(World, ContactKeptBetweenEvaluationsFindsWhatAFreshSearchFinds) {
  // the term keeps the feature pairs it found while no vertex moves more than a margin (a few
  // dhat) from where it found them; a cube turned over another, its lowest corner sliding across
  // the lower one's top face (30 dhat in 60 moves, beyond any margin) while sinking from above
  // the barrier band to a fifth of it, evaluated by one term along the way and by a fresh term
  // at every state (its own search there)
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.use_modes = 6;
  sim::Simulator A(ms, o), B(ms, o);
  const long n4 = A.state().cols();
  Eigen::Isometry3d turned(Eigen::AngleAxisd(0.5, Eigen::Vector3d(0.3, 1, 0.2).normalized()));
  Eigen::Vector3d corner(0, kSide, 0);
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d v = turned.linear() * Eigen::Vector3d(c & 1, (c >> 1) & 1, (c >> 2) & 1) * kSide;
    if (v.y() < corner.y()) corner = v;
  }
  const double dh = 0.01;
  turned.pretranslate(Eigen::Vector3d(0.1, kSide + 1.2 * dh, 0.25) - corner);
  std::vector<sim::ContactBody> bodies = {cube_contact_body(A, Eigen::Isometry3d::Identity(), 0, "lower"),
                                          cube_contact_body(B, turned, n4, "upper")};
  for (sim::ContactBody& b : bodies) b.distance = dh;
  HandleMatrix Z = HandleMatrix::Zero(3, 2 * n4);
  sim::ObjectContactTerm kept(bodies, 0, Z);
  // the handle change c^T that moves every vertex by one unit (the weights hold the constants):
  // a^T c = 1 in the least-squares sense
  const MatrixX& a = bodies[1].vertices.a;
  const VectorX c = (a * a.transpose()).ldlt().solve(a * VectorX::Ones(a.cols()));
  ASSERT_LT((a.transpose() * c - VectorX::Ones(a.cols())).cwiseAbs().maxCoeff(), 1e-8);
  int touching = 0;
  for (int k = 1; k <= 60; ++k) {
    // the upper cube (in its own frame): across by dhat / 2, down by dhat / 60
    const Eigen::Vector3d move = turned.linear().transpose() * Eigen::Vector3d(0.5 * dh, -dh / 60, 0);
    Z.middleCols(n4, n4) += move * c.transpose();
    HandleMatrix G = HandleMatrix::Zero(3, 2 * n4), G_fresh = G;
    const double E = kept.evaluate(Z, &G, nullptr);
    const double E_fresh = sim::ObjectContactTerm(bodies, 0, Z).evaluate(Z, &G_fresh, nullptr);
    ASSERT_TRUE(std::isfinite(E_fresh)) << "move " << k;
    EXPECT_NEAR(E, E_fresh, 1e-12 * std::max(1.0, std::abs(E_fresh))) << "move " << k;
    EXPECT_LT((G - G_fresh).cwiseAbs().maxCoeff(), 1e-10 * std::max(1.0, G_fresh.cwiseAbs().maxCoeff())) << "move " << k;
    if (E_fresh > 0) ++touching;
  }
  EXPECT_GT(touching, 30) << "the moves should bring the corner into the band";
}

TEST(World, AHeadOnCollisionConservesMomentumAndTheCubesNeverOverlap) {
  // two equal cubes in free flight at +-2 m/s along x, 0.1 m apart: they meet in the first
  // steps and bounce. The contact's forces are equal and opposite, so the total momentum stays
  // where it was (to the Newton tolerance, set tight here); no triangle of one surface meets
  // one of the other (CGAL's exact test) after any step or any Newton iteration
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.solver.tolerance = 1e-10;
  o.initial_velocity = {2, 0, 0};
  sim::Simulator A(ms, o);
  o.initial_velocity = {-2, 0, 0};
  sim::Simulator B(ms, o);
  sim::World world;
  world.add_object(A, Eigen::Isometry3d::Identity(), cube_surface(), "left cube");
  world.add_object(B, placed_at({kSide + 0.1, 0, 0}), cube_surface(), "right cube");
  const Eigen::Vector3d p0 = momentum(A, ms) + momentum(B, ms);
  const double scale = momentum(A, ms).norm();
  ASSERT_GT(scale, 0);
  const auto sa = A.skin(cube_surface().V), sb = B.skin(cube_surface().V);
  const Eigen::Isometry3d right = placed_at({kSide + 0.1, 0, 0});
  EveryIterate iterates;
  iterates.watch(world, {&A, &B}, {Eigen::Isometry3d::Identity(), right});
  double closest = 1;
  for (int k = 0; k < 30; ++k) {
    const auto r = world.step();
    ASSERT_TRUE(r.converged) << k << ": " << r.message;
    const Eigen::Vector3d p = momentum(A, ms) + momentum(B, ms);
    EXPECT_LT((p - p0).norm(), 1e-6 * scale) << "step " << k;
    ASSERT_EQ(fft::intersecting_triangle_pairs(deformed(A, sa, Eigen::Isometry3d::Identity()), deformed(B, sb, right)), 0)
        << "step " << k;
    const double gap = world.contact_gap();
    ASSERT_GT(gap, 0) << "step " << k;
    closest = std::min(closest, gap);
  }
  EXPECT_GT(iterates.seen, 30);
  EXPECT_EQ(iterates.crossing, 0) << "of " << iterates.seen << " Newton iterates";
  EXPECT_LT(closest, 1e-3 * kSide);  // they touched (within the barrier's band)
  EXPECT_LT(momentum(A, ms).x(), 0);  // and bounced back
  EXPECT_GT(momentum(B, ms).x(), 0);
}

TEST(World, CubesMeetingEdgeOnEdgeDoNotPassThroughEachOther) {
  // the left cube turned 45 degrees about y leads with a vertical edge, the right one turned about
  // y and then x leads with an edge across it: they meet edge against edge, no vertex first. At
  // 3 m/s each, after every step and every Newton iteration no triangles of the two meet
  // (CGAL's exact test)
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.solver.max_iterations = 200;  // the edge-on-edge impact does not converge in the default 60 (docs/simulation.md)
  o.initial_velocity = {3, 0, 0};
  sim::Simulator A(ms, o);
  o.initial_velocity = {-3, 0, 0};
  sim::Simulator B(ms, o);
  const Eigen::Vector3d c(0.25, 0.25, 0.25);
  Eigen::Isometry3d left = Eigen::Isometry3d::Identity(), right = Eigen::Isometry3d::Identity();
  left.rotate(Eigen::AngleAxisd(kPi / 4, Eigen::Vector3d::UnitY()));
  left.translate(-c);
  right.pretranslate(Eigen::Vector3d(0.8, 0, 0));
  right.rotate(Eigen::AngleAxisd(kPi / 4, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(kPi / 4, Eigen::Vector3d::UnitY()));
  right.translate(-c);
  sim::World world;
  world.add_object(A, left, cube_surface(), "left cube");
  world.add_object(B, right, cube_surface(), "right cube");
  const auto sa = A.skin(cube_surface().V), sb = B.skin(cube_surface().V);
  EveryIterate iterates;
  iterates.watch(world, {&A, &B}, {left, right});
  for (int k = 0; k < 20; ++k) {
    const auto r = world.step();
    ASSERT_TRUE(r.converged) << k << ": " << r.message;
    ASSERT_EQ(fft::intersecting_triangle_pairs(deformed(A, sa, left), deformed(B, sb, right)), 0) << "step " << k;
  }
  EXPECT_GT(iterates.seen, 20);
  EXPECT_EQ(iterates.crossing, 0) << "of " << iterates.seen << " Newton iterates";
  EXPECT_LT(momentum(A, ms).x(), 0.9 * 3 * A.mass());  // they met: the left cube lost momentum to the right one
}

TEST(World, AStackOfFiveCubesComesToRestOnTheGround) {
  // five cubes 1 mm apart above the ground fall and settle in 2 s: at the end the stack moves
  // less than 1e-4 of a cube per second, no two neighbours' surfaces meet (CGAL's exact test)
  // after any step, the ground carries the whole weight and each contact the cubes above it
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  o.gravity = {0, -9.81, 0};
  o.solver.max_iterations = 200;  // the landing step took 61 here (contact scenes: docs/scene.md)
  std::vector<std::unique_ptr<sim::Simulator>> cubes;
  sim::WorldContact contact;
  contact.friction = 0.5;
  sim::World world(contact);
  const double spacing = kSide + 1e-3;
  for (int k = 0; k < 5; ++k) {
    cubes.push_back(std::make_unique<sim::Simulator>(ms, o));
    sim::GroundContact ground;
    ground.offset = -(1e-3 + k * spacing);  // the ground at world y = -1 mm, in this cube's frame
    ground.friction = 0.5;
    if (k == 0) cubes.back()->set_ground(ground, fft::surface_samples(kSide));
    world.add_object(*cubes.back(), placed_at({0, k * spacing, 0}), cube_surface(), "cube " + std::to_string(k));
  }
  std::vector<sim::SkinnedPoints> surfaces;
  for (const auto& c : cubes) surfaces.push_back(c->skin(cube_surface().V));
  Points centre(1, 3);
  centre << 0.25, 0.25, 0.25;
  const auto probe = cubes[4]->skin(centre);
  double top_before = 0;
  for (int k = 0; k < 120; ++k) {
    const auto r = world.step();
    ASSERT_TRUE(r.converged) << k << ": " << r.message;
    for (int c = 0; c + 1 < 5; ++c)
      ASSERT_EQ(fft::intersecting_triangle_pairs(deformed(*cubes[size_t(c)], surfaces[size_t(c)], placed_at({0, c * spacing, 0})),
                                                 deformed(*cubes[size_t(c + 1)], surfaces[size_t(c + 1)], placed_at({0, (c + 1) * spacing, 0}))),
                0)
          << "cubes " << c << " and " << c + 1 << " at step " << k;
    ASSERT_GT(cubes[0]->ground_gap(), 0);
    if (k == 89) top_before = probe.positions(cubes[4]->state())(0, 1);
  }
  const double drift = std::abs(probe.positions(cubes[4]->state())(0, 1) - top_before);  // over the last 0.5 s
  EXPECT_LT(drift, 0.5 * 1e-4 * kSide) << "the top cube still moves " << drift << " m in 0.5 s";
  const double weight = 5 * cubes[0]->mass() * 9.81;
  EXPECT_NEAR(cubes[0]->ground_force().y() / weight, 1.0, 0.01);
  // each cube carries the ones above it
  EXPECT_NEAR(world.contact_force(4).y() / (weight / 5), 1.0, 0.01);
  EXPECT_NEAR(-world.contact_force(0).y() / (4 * weight / 5), 1.0, 0.01);
}

TEST(World, APairsOwnFrictionTakesThePlaceOfTheWorldsDefault) {
  // a cube sliding at 1 m/s over another that stands on the ground (ground friction 1, so the
  // lower one stays): once it has landed, the friction between them is Coulomb's, its tangential
  // force mu times the normal one, with mu the world's default (0.1) or the pair's (0.4)
  const auto& ms = stiff_cube();
  for (const double pair : {-1.0, 0.4}) {
    sim::SimulatorOptions o;
    o.gravity = {0, -9.81, 0};
    o.solver.max_iterations = 200;
    sim::Simulator lower(ms, o);
    o.initial_velocity = {1, 0, 0};
    sim::Simulator upper(ms, o);
    sim::GroundContact ground;
    ground.offset = -1e-3;
    ground.friction = 1;
    lower.set_ground(ground, fft::surface_samples(kSide));
    sim::WorldContact contact;
    contact.friction = 0.1;
    sim::World world(contact);
    world.add_object(lower, Eigen::Isometry3d::Identity(), cube_surface(), "lower cube");
    world.add_object(upper, placed_at({0, kSide + 1e-3, 0}), cube_surface(), "upper cube");
    if (pair >= 0) world.set_friction(0, 1, pair);
    for (int k = 0; k < 15; ++k) {
      const auto r = world.step();
      ASSERT_TRUE(r.converged) << k << ": " << r.message;
    }
    const Eigen::Vector3d f = world.contact_force(1);
    ASSERT_GT(f.y(), 0.9 * upper.mass() * 9.81);  // it has landed
    EXPECT_NEAR(-f.x() / f.y(), pair >= 0 ? pair : 0.1, 0.03 * (pair >= 0 ? pair : 0.1)) << "force " << f.transpose();
    EXPECT_GT(momentum(upper, ms).x(), 0);  // still sliding
  }
  sim::World two;
  EXPECT_THROW(two.set_friction(0, 1, 0.5), Error);  // no such objects
}

TEST(World, ObjectsThatStartInsideEachOtherAreRefusedNamingBoth) {
  const auto& ms = stiff_cube();
  sim::SimulatorOptions o;
  sim::Simulator A(ms, o), B(ms, o);
  sim::World world;
  world.add_object(A, Eigen::Isometry3d::Identity(), cube_surface(), "objects[0] (cube.h5)");
  try {
    world.add_object(B, placed_at({0.2, 0.1, 0.05}), cube_surface(), "objects[1] (cube.h5)");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("objects[1] (cube.h5) starts inside objects[0] (cube.h5)"), std::string::npos) << m;
    EXPECT_NE(m.find("move one of them apart"), std::string::npos) << m;
  }
  EXPECT_EQ(world.objects(), 1);  // the refused object is not kept
}

TEST(World, BundledBoxDropLandsEveryObjectInTheBoxWithoutCrossings) {
  fft::TempDir dir;
  const std::string scenes = std::string(FREEFORM_SOURCE_DIR) + "/data/scenes/";
  for (const char* name : {"spot_small_modes", "udon_free_modes"})
    io::write_mode_file(pipeline::build(io::read_build_config(scenes + name + ".json", {})), dir.file(std::string(name) + ".h5"));
  scene::Scene sc = scene::read_scene(scenes + "box_drop.json");
  ASSERT_EQ(sc.objects.size(), 4u);
  for (auto& o : sc.objects)
    o.modes = dir.file(o.modes.find("udon") != std::string::npos ? "udon_free_modes.h5" : "spot_small_modes.h5");
  sc.output.vtu = false;
  sc.output.png_frames.clear();
  sc.output.every = 5;
  const auto summary = scene::run_scene(sc, dir.file("out"));
  EXPECT_EQ(summary.not_converged, 0);
  auto mesh = [&](const std::string& body, long frame) {
    char name[64];
    std::snprintf(name, sizeof name, "%s_%05ld.obj", body.c_str(), frame);
    return geometry::read_triangle_mesh(dir.file("out/meshes/" + std::string(name)));
  };
  const geometry::TriangleMesh box = mesh("collider_0", 0);
  const Eigen::Vector3d lo = box.V.colwise().minCoeff().transpose(), hi = box.V.colwise().maxCoeff().transpose();
  for (long f = 0; f <= 120; f += 5) {
    std::vector<geometry::TriangleMesh> objects;
    for (int i = 0; i < 4; ++i) objects.push_back(mesh("object_" + std::to_string(i), f));
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(fft::intersecting_triangle_pairs(objects[size_t(i)], box), 0) << "frame " << f << ": object " << i << " crosses the box";
      for (int j = i + 1; j < 4; ++j)
        EXPECT_EQ(fft::intersecting_triangle_pairs(objects[size_t(i)], objects[size_t(j)]), 0)
            << "frame " << f << ": objects " << i << " and " << j << " cross";
    }
    if (f == 120) {
      for (int i = 0; i < 4; ++i) {
        const auto& V = objects[size_t(i)].V;
        // inside the box's walls, down on its floor
        EXPECT_GT(V.col(0).minCoeff(), lo.x()) << i;
        EXPECT_LT(V.col(0).maxCoeff(), hi.x()) << i;
        EXPECT_GT(V.col(2).minCoeff(), lo.z()) << i;
        EXPECT_LT(V.col(2).maxCoeff(), hi.z()) << i;
        EXPECT_GT(V.col(1).minCoeff(), lo.y()) << i;
        EXPECT_LT(V.col(1).minCoeff(), lo.y() + 0.3) << i;
      }
    }
  }
}

TEST(World, TheSameCollisionInMillimetresIsTheMetresOneScaled) {
  // two cubes thrown at each other while falling, once in metres (0.5 m, E 1e8 Pa, 500 kg/m^3,
  // 2 m/s, g 9.81 m/s^2) and once in millimetres and kilograms (500 mm, E 1e5 kg/(mm s^2),
  // 5e-7 kg/mm^3, 2000 mm/s, g 9810 mm/s^2): the automatic contact settings (dhat, kappa, slip)
  // and the Newton tolerance follow the object's size and weight, so every surface point in
  // millimetres is the metres one times 1000: to 5e-8 of the size with the stiffness fixed, to
  // 3.5e-7 with it adapted during the solve (its decisions depend on the path Newton takes,
  // which rounding changes); a fitted cubature's greedy choice of points also follows rounding
  // (1.4e-5 apart), so both use the full quadrature
  const modes::ModeSet metres = fft::contact_cube(0.5, 1e8, 500), millimetres = fft::contact_cube(500, 1e5, 5e-7);
  auto run = [](const modes::ModeSet& ms, double unit) {
    sim::SimulatorOptions o;
    o.solver.tolerance = 1e-10;
    o.solver.max_iterations = 200;  // the impact, at this tolerance
    o.cubature = sim::CubatureMethod::Full;
    o.gravity = {0, -9.81 * unit, 0};
    sim::WorldContact contact;
    contact.friction = 0.3;
    sim::World world(contact);
    o.initial_velocity = {2 * unit, 0.5 * unit, 0};
    auto A = std::make_unique<sim::Simulator>(ms, o);
    o.initial_velocity = {-2 * unit, 0, 0};
    auto B = std::make_unique<sim::Simulator>(ms, o);
    const geometry::TriangleMesh surface = io::box_surface({0, 0, 0}, Eigen::Vector3d::Constant(0.5 * unit), 6);
    const Eigen::Isometry3d right = placed_at({0.6 * unit, 0.1 * unit, 0.2 * unit});
    world.add_object(*A, Eigen::Isometry3d::Identity(), surface, "left cube");
    world.add_object(*B, right, surface, "right cube");
    for (int k = 0; k < 30; ++k) {
      const auto r = world.step();
      EXPECT_TRUE(r.converged) << k << ": " << r.message;
    }
    Points out(2 * surface.V.rows(), 3);
    out.topRows(surface.V.rows()) = A->skin(surface.V).positions(A->state());
    const Points xb = B->skin(surface.V).positions(B->state());
    for (long v = 0; v < xb.rows(); ++v) out.row(surface.V.rows() + v) = (right * Eigen::Vector3d(xb.row(v).transpose())).transpose();
    return Points(out / unit);
  };
  ASSERT_EQ(metres.weights.cols(), millimetres.weights.cols());
  const Points in_metres = run(metres, 1), in_millimetres = run(millimetres, 1000);
  const Points at_start = io::box_surface({0, 0, 0}, Eigen::Vector3d::Constant(0.5), 6).V;
  EXPECT_GT((in_metres.topRows(at_start.rows()) - at_start).rowwise().norm().minCoeff(), 0.1);  // they moved
  EXPECT_LT((in_millimetres - in_metres).rowwise().norm().maxCoeff(), 1e-6 * 0.5);
}

TEST(World, AnOffsetImpactConvergesWithTheDefaultBudget) {
  // two 0.3 m blocks at 1.5 and -1 m/s, the right one 5 cm higher: they meet corner-and-edge
  // first, and the impact step takes the world's Newton more iterations than a step alone is
  // given (61-85 in the native build, just under 60 in the portable one). The default contact
  // budget carries every step; a budget of 20 does not, so the impact is a hard one
  modes::BuildSettings s;
  s.input = "box:0.3x0.3x0.3";
  s.modes = 6;
  s.complete_clusters = true;
  s.material = {1e6, 0.3, 800};
  const modes::ModeSet block = pipeline::build(s);  // the fitted rule once, for every simulator below
  const geometry::TriangleMesh surface = io::box_surface({0, 0, 0}, {0.3, 0.3, 0.3}, 6);
  auto failed_steps = [&](int contact_iterations) {
    sim::SimulatorOptions o;
    o.solver.contact_iterations = contact_iterations;
    o.initial_velocity = {1.5, 0, 0};
    sim::Simulator left(block, o);
    o.initial_velocity = {-1.0, 0, 0};
    sim::Simulator right(block, o);
    sim::World world;
    world.add_object(left, Eigen::Isometry3d::Identity(), surface, "left");
    world.add_object(right, Eigen::Isometry3d(Eigen::Translation3d(0.4, 0.05, 0)), surface, "right");
    int failed = 0;
    std::string message;
    for (int k = 0; k < 30; ++k) {
      const sim::StepReport r = world.step();
      if (!r.converged) ++failed, message = r.message;
      EXPECT_GT(world.contact_gap(), 0) << "step " << k;
    }
    if (failed > 0) EXPECT_NE(message.find("solver.contact_iterations"), std::string::npos) << message;
    return failed;
  };
  EXPECT_EQ(failed_steps(sim::SolverSettings{}.contact_iterations), 0);
  EXPECT_GT(failed_steps(20), 0);
}
