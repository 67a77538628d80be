// ffbench_world: steps per second of a world of N objects in contact against N (docs/benchmarks.md,
// "Objects in contact"). A row of N cubes (0.5 m, E 1e7 Pa, m modes each) stands on the ground
// 1 mm apart, every other one pushed toward its neighbour at 0.2 m/s, so that neighbours
// collide, rub and rest on the ground together (implicit Euler, h = 1/60 s, gravity, friction
// 0.3 unless --friction). Medians over --repeat runs of --steps steps, one thread, timed after --settle steps that
// are not; --rest pushes nothing (the cubes stand on the ground). N = 1 is also run without the
// ground (free fall): the price of resting contact for one object.
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstdio>
#include <memory>

#include "freeform/freeform.hpp"
#include "freeform/io/surface_output.hpp"
#include "freeform/sim/simulator.hpp"
#include "freeform/sim/world.hpp"

namespace ff = freeform;

namespace {

constexpr double kSide = 0.5, kGap = 1e-3;

struct Run {
  double steps_per_second = 0, newton_per_step = 0, factorizations_per_step = 0, watchdog_per_step = 0, watchdog_kept_per_step = 0;
  bool converged = true;
};

struct Contact {
  double friction = 0.3, slip_velocity = 0;  // 0: the automatic 1e-5 L/s
};

Run run_row(const ff::modes::ModeSet& modes, int objects, int settle, int steps, bool ground, bool pushed, double tolerance,
            bool watchdog, const Contact& friction) {
  ff::sim::SimulatorOptions o;
  o.solver.tolerance = tolerance;
  o.solver.watchdog = watchdog;
  o.time_step = 1.0 / 60;
  o.gravity = {0, -9.81, 0};
  o.solver.max_iterations = 200;
  std::vector<std::unique_ptr<ff::sim::Simulator>> sims;
  ff::sim::WorldContact contact;
  contact.friction = friction.friction;
  contact.slip_velocity = friction.slip_velocity;
  ff::sim::World world(contact);
  const ff::geometry::TriangleMesh surface = ff::io::box_surface({0, 0, 0}, {kSide, kSide, kSide}, 6);
  for (int i = 0; i < objects; ++i) {
    o.initial_velocity = {i % 2 || !pushed ? 0.0 : 0.2, 0, 0};
    sims.push_back(std::make_unique<ff::sim::Simulator>(modes, o));
    Eigen::Isometry3d placement = Eigen::Isometry3d::Identity();
    placement.translation() = Eigen::Vector3d(i * (kSide + kGap), kGap, 0);
    if (ground) {
      ff::sim::GroundContact g;
      g.friction = friction.friction;
      g.slip_velocity = friction.slip_velocity;
      g.offset = -kGap;  // y >= -1 mm in the cube's own frame: the world's ground at y = 0
      sims.back()->set_ground(g, surface.V);
    }
    world.add_object(*sims.back(), placement, surface, "cube " + std::to_string(i));
  }
  Run r;
  for (int k = 0; k < settle; ++k) r.converged = world.step().converged && r.converged;
  long iterations = 0, factorizations = 0, watchdog_steps = 0, watchdog_kept = 0;
  ff::Stopwatch clock;
  for (int k = 0; k < steps; ++k) {
    const ff::sim::StepReport s = world.step();
    iterations += s.iterations;
    factorizations += s.factorizations;
    watchdog_steps += s.watchdog_steps;
    watchdog_kept += s.watchdog_accepted;
    r.converged = r.converged && s.converged;
  }
  r.steps_per_second = steps / clock.seconds();
  r.newton_per_step = double(iterations) / steps;
  r.factorizations_per_step = double(factorizations) / steps;
  r.watchdog_per_step = double(watchdog_steps) / steps;
  r.watchdog_kept_per_step = double(watchdog_kept) / steps;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ffbench_world: steps per second of a world of N cubes in contact against N"};
  std::vector<int> counts = {1, 2, 5, 10, 20};
  int m = 16, steps = 60, repeat = 3, settle = 0;
  double tolerance = 0;
  bool rest = false, verbose = false, no_watchdog = false;
  Contact friction;
  app.add_option("--objects", counts, "numbers of cubes");
  app.add_option("--modes", m, "modes per cube")->check(CLI::PositiveNumber);
  app.add_option("--steps", steps, "steps per run")->check(CLI::PositiveNumber);
  app.add_option("--repeat", repeat, "runs per count (median)")->check(CLI::PositiveNumber);
  app.add_option("--settle", settle, "steps before the timed ones")->check(CLI::NonNegativeNumber);
  app.add_option("--tolerance", tolerance, "Newton tolerance (largest point move / L; 0: the default for time steps)")->check(CLI::NonNegativeNumber);
  app.add_flag("--no-watchdog", no_watchdog, "plain backtracking when a full Newton step raises the energy (every solve)");
  app.add_option("--friction", friction.friction, "friction coefficient, between the cubes and with the ground")->check(CLI::NonNegativeNumber);
  app.add_option("--slip-velocity", friction.slip_velocity, "v_slip (m/s; 0: automatic, 1e-5 of the size per second)")->check(CLI::NonNegativeNumber);
  app.add_flag("--rest", rest, "no cube pushed: they stand on the ground");
  app.add_flag("-v,--verbose", verbose, "also debug messages (the world's groups, each Newton iteration)");
  CLI11_PARSE(app, argc, argv);
  tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  ff::logger()->set_level(verbose ? spdlog::level::debug : spdlog::level::warn);
  ff::modes::BuildSettings s;
  s.input = "box:0.5x0.5x0.5";
  s.modes = m;
  s.kernel_spacing = kSide / 4;
  s.material = {1e7, 0.3, 500};
  ff::modes::ModeSet modes = ff::modes::build_modes(s);
  ff::sim::store_fitted_cubature(modes);
  std::printf("objects,handles,ground,pushed,settle,steps_per_second,newton_per_step,factorizations_per_step,watchdog_per_step,watchdog_kept_per_step,converged\n");
  auto report = [&](int n, bool ground) {
    std::vector<Run> runs;
    for (int k = 0; k < repeat; ++k) runs.push_back(run_row(modes, n, settle, steps, ground, !rest, tolerance, !no_watchdog, friction));
    std::sort(runs.begin(), runs.end(), [](const Run& a, const Run& b) { return a.steps_per_second < b.steps_per_second; });
    const Run& mid = runs[runs.size() / 2];
    const bool all = std::all_of(runs.begin(), runs.end(), [](const Run& r) { return r.converged; });
    std::printf("%d,%d,%d,%d,%d,%.2f,%.2f,%.2f,%.2f,%.2f,%d\n", n, n * m, int(ground), int(!rest), settle, mid.steps_per_second,
                mid.newton_per_step, mid.factorizations_per_step, mid.watchdog_per_step, mid.watchdog_kept_per_step, int(all));
    std::fflush(stdout);
  };
  for (int n : counts) {
    if (n == 1) report(1, false);
    report(n, true);
  }
  return 0;
}
