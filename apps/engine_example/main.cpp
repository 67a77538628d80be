// An engine's use of FreeForm through the installed package only (find_package(FreeForm)):
// load a mode file (or build one), drive one end like a robot gripper by setting its target
// every frame, push the middle with a force the engine computes every frame, keep the bar above
// a floor with an energy term of the engine's own and above FreeForm's ground (a contact barrier
// with friction), stop it with a plate the engine moves every frame (a collider), step, and read
// deformed positions of arbitrary points and the ground's and the plate's forces. Then two free
// blocks thrown at each other in a world (one solve of both, contact between them), with the
// force of one on the other read back. Between them, the bar's static sag and an estimate of its
// error without a reference.
//   engine_example [modes.h5]
#include <freeform/freeform.hpp>
#include <freeform/io/surface_output.hpp>
#include <freeform/sim/error_estimate.hpp>
#include <freeform/sim/simulator.hpp>
#include <freeform/sim/world.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

int main(int argc, char** argv) {
  namespace ff = freeform;
  const auto gripper = ff::geometry::Region::half_space({-1, 0, 0}, -1.9);  // x >= 1.9
  const auto clamp = ff::geometry::Region::half_space({1, 0, 0}, 0.1);      // x <= 0.1
  ff::modes::ModeSet modes;
  if (argc > 1) {
    modes = ff::io::read_mode_file(argv[1]);
  } else {
    ff::modes::BuildSettings s;
    s.input = "box:2x0.4x0.4";
    s.modes = 12;
    s.material = {2e5, 0.4, 1000};
    s.held_regions = {clamp};
    s.driven_regions = {gripper};
    modes = ff::pipeline::build(s);  // the modes and their dynamics cubature, as ffbuild writes them
  }
  ff::sim::SimulatorOptions options;
  options.time_step = 1.0 / 60;
  options.gravity = {0, -9.81, 0};
  ff::sim::Simulator sim(modes, options);
  sim.add_held(clamp);
  const auto [gripper_id, exact] = sim.add_driven(gripper, {});
  std::printf("gripper is %s\n", exact ? "exact (its own handle)" : "held by penalties");

  ff::Points probe(2, 3);
  probe << 1.0, 0.2, 0.2,   // middle of the bar
      2.0, 0.2, 0.2;        // inside the gripper
  const auto probes = sim.skin(probe);
  // the engine's floor at y = -0.05 on the bar's bottom corners: a one-sided quadratic on their
  // gap, with its gradient and Hessian over the handles (the objective's layout, simulator.hpp)
  ff::Points corners(4, 3);
  corners << 0.5, 0, 0, 1.0, 0, 0, 1.5, 0, 0, 1.0, 0, 0.4;
  const auto floor_points = sim.skin(corners);
  const long N4 = 4 * sim.handles();
  sim.add_energy_term([&](const ff::sim::HandleMatrix& Z, ff::sim::HandleMatrix* g, ff::MatrixX* H) {
    const double k = 1e5, floor_y = -0.05;
    double E = 0;
    for (long i = 0; i < floor_points.size(); ++i) {
      const double gap = floor_points.position(Z, i).y() - floor_y;
      if (gap >= 0) continue;
      E += 0.5 * k * gap * gap;
      if (g) g->row(1) += k * gap * floor_points.a.col(i).transpose();
      if (H) H->block(N4, N4, N4, N4) += k * floor_points.a.col(i) * floor_points.a.col(i).transpose();
    }
    return E;
  });
  // FreeForm's own ground a little lower, on the same corners: no corner ever crosses it
  ff::sim::GroundContact ground;
  ground.offset = -0.1;
  ground.friction = 0.5;
  sim.set_ground(ground, corners);
  // a plate (two triangles, 0.6 x 0.6 m in its own z = 0 plane) beside the bar's middle, which
  // the push drives toward it; the engine moves it in by 17 cm over the run, pose set every frame
  ff::geometry::TriangleMesh plate;
  plate.V.resize(4, 3);
  plate.V << -0.3, -0.3, 0, 0.3, -0.3, 0, 0.3, 0.3, 0, -0.3, 0.3, 0;
  plate.F.resize(2, 3);
  plate.F << 0, 1, 2, 0, 2, 3;
  ff::Points side(25, 3);  // contact samples on the bar's +z face around the middle
  for (int i = 0; i < 5; ++i)
    for (int k = 0; k < 5; ++k) side.row(5 * i + k) << 0.8 + 0.1 * i, 0.1 * k, 0.4;
  auto plate_at = [](double z) { return Eigen::Isometry3d(Eigen::Translation3d(1.0, 0.2, z)); };
  const int plate_id = sim.add_collider(plate, {}, side, plate_at(0.6), "plate");
  const auto middle = sim.skin(probe.topRows(1));
  for (int frame = 1; frame <= 60; ++frame) {
    // a push on the middle the engine computes every frame (here: growing sideways)
    sim.set_point_forces(middle, ff::Points(Eigen::RowVector3d(0, 0, 2.0 * frame)));
    // the gripper lifts and turns about the bar's axis
    const double t = frame * options.time_step;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.8 * t, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Vector3d centre(2.0, 0.2, 0.2);
    const Eigen::Vector3d t_world = centre - R * centre + Eigen::Vector3d(0, 0.3 * t, 0);
    sim.set_driven_target(gripper_id, R, t_world);
    sim.set_collider_pose(plate_id, plate_at(0.6 - 0.17 * frame / 60.0));
    const auto report = sim.step();
    if (!report.converged) {
      std::fprintf(stderr, "frame %d: %s\n", frame, report.message.c_str());
      return 1;
    }
    if (frame % 20 == 0) {
      const ff::Points x = probes.positions(sim.state());
      const Eigen::Vector3d expected = R * probe.row(1).transpose() + t_world;
      std::printf("frame %d: middle (%.4f, %.4f, %.4f), gripper point off its target by %.2e m, %d Newton iterations, "
                  "ground force %.3g N, plate force %.3g N, plate gap %.3g m\n",
                  frame, x(0, 0), x(0, 1), x(0, 2), (x.row(1).transpose() - expected).norm(), report.iterations,
                  sim.ground_force().y(), sim.collider_force(plate_id).z(), sim.collider_gap(plate_id));
      if (!(sim.collider_gap(plate_id) > 0)) return 1;
      if ((x.row(1).transpose() - expected).norm() > 1e-9) return 1;
    }
  }

  // the bar's static sag under its own weight (the gripper at rest), and how far the reduced
  // answer is from the truth, estimated without a reference: the build run again for 4x the
  // modes, and that space's Newton from the answer (sim/error_estimate.hpp)
  ff::sim::SimulatorOptions at_rest = options;
  at_rest.is_static = true;
  ff::sim::Simulator sag(modes, at_rest);
  ff::sim::StaticErrorEstimator estimator = ff::sim::make_error_estimator(modes, sag.modes_used(), at_rest);
  for (ff::sim::Simulator* s : {&sag, &estimator.enlarged()}) {
    s->add_held(clamp);
    s->add_driven(gripper, {});
  }
  for (int step = 1; step <= 4; ++step)
    if (!sag.solve_static(step / 4.0).converged) return 1;
  const ff::sim::ErrorEstimate error = estimator.estimate(sag, 1.0, probe);
  std::printf("static sag: middle %.4f m down; estimated error (against %ld modes) normalized MSE %.2e, max %.2e over the body, "
              "%.2f s\n",
              -(sag.skin(probe.topRows(1)).positions(sag.state())(0, 1) - probe(0, 1)), error.enlarged_modes,
              error.body.normalized_mse, error.body.normalized_max, error.seconds);
  if (!(error.body.normalized_max < 0.1)) return 1;

  // two free blocks in a world: each its own simulator (its own frame, gravity off), placed
  // apart along x and thrown at each other; the world solves both together with the contact
  ff::modes::BuildSettings block;
  block.input = "box:0.3x0.3x0.3";
  block.modes = 6;
  block.complete_clusters = true;
  block.material = {1e6, 0.3, 800};
  const ff::modes::ModeSet block_modes = ff::pipeline::build(block);
  ff::sim::SimulatorOptions free_flight;
  free_flight.initial_velocity = {1.5, 0, 0};
  ff::sim::Simulator left(block_modes, free_flight);
  free_flight.initial_velocity = {-1.5, 0, 0};
  ff::sim::Simulator right(block_modes, free_flight);
  const ff::geometry::TriangleMesh surface = ff::io::box_surface({0, 0, 0}, {0.3, 0.3, 0.3}, 6);
  ff::sim::World world;
  world.add_object(left, Eigen::Isometry3d::Identity(), surface, "left block");
  world.add_object(right, Eigen::Isometry3d(Eigen::Translation3d(0.4, 0.05, 0)), surface, "right block");
  double hardest = 0;
  for (int frame = 1; frame <= 30; ++frame) {
    const auto report = world.step();
    if (!report.converged || !(world.contact_gap() > 0)) {
      std::fprintf(stderr, "world frame %d: %s\n", frame, report.message.c_str());
      return 1;
    }
    hardest = std::max(hardest, -world.contact_force(0).x());
  }
  std::printf("blocks: largest push of the right block on the left %.3g N, smallest gap %.3g m at the end\n", hardest,
              world.contact_gap());
  return hardest > 0 ? 0 : 1;
}
