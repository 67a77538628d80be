// ffbench_sim: steps per second of the reduced simulator on the beam of EVALUATION.md
// (implicit Euler, h = 1/60 s, gravity, one end held by boundary-aware modes), for several m
// and cubature sizes, with the error the cubature costs: the tip position after 60 steps
// against the same run with the full quadrature. Medians over --repeat runs, one thread.
#include <CLI/CLI.hpp>
#include <Eigen/Cholesky>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "freeform/freeform.hpp"
#include "freeform/sim/simulator.hpp"

namespace ff = freeform;

// The dynamic beam's simulator options with cubature `rule` (implicit Euler, h = 1/60 s, gravity).
ff::sim::SimulatorOptions beam_options(const std::string& rule) {
  ff::sim::SimulatorOptions o;
  o.time_step = 1.0 / 60;
  o.gravity = {0, -9.81, 0};
  o.cubature = ff::parse_option<ff::sim::CubatureMethod>(rule, "--cubature");
  return o;
}

// The beam's modes at m, with the stored fitted rule when a fitted one is asked for.
ff::modes::ModeSet beam_modes(ff::modes::BuildSettings s, int m, const std::vector<std::string>& cubatures) {
  s.modes = m;
  ff::modes::ModeSet modes = ff::modes::build_modes(s);
  if (std::count(cubatures.begin(), cubatures.end(), "fitted")) ff::sim::store_fitted_cubature(modes);
  return modes;
}

// The locking-free term's price per Newton iteration, apart from how many iterations a scene
// takes: both energies evaluated at the same state (the projected run's after `steps` steps),
// alternately, so that the machine's drift hits both alike; medians of `repeat` evaluations.
int volumetric_cost(ff::modes::BuildSettings s, const ff::geometry::Region& held, const std::vector<int>& ms,
                    const std::vector<std::string>& cubatures, int repeat, int steps) {
  std::printf("m,cubature,cubature_points,gradient_ms_pointwise,gradient_ms_projected,gradient_ratio,"
              "hessian_ms_pointwise,hessian_ms_projected,hessian_ratio\n");
  for (int m : ms) {
    const ff::modes::ModeSet modes = beam_modes(s, m, cubatures);
    for (const std::string& rule : cubatures) {
      std::vector<ff::sim::Simulator> sims;
      for (const auto volumetric : {ff::sim::VolumetricMode::Pointwise, ff::sim::VolumetricMode::Projected}) {
        ff::sim::SimulatorOptions o = beam_options(rule);
        o.solver.volumetric = volumetric;
        sims.emplace_back(modes, o);
        sims.back().add_held(held);
      }
      for (int k = 0; k < steps; ++k) sims[1].step();
      const ff::sim::HandleMatrix Z = sims[1].state();
      std::vector<double> t[2][2];  // [with Hessian][pointwise, projected]
      ff::sim::HandleMatrix g;
      ff::MatrixX H;
      for (int r = 0; r < repeat; ++r)
        for (int hess = 0; hess < 2; ++hess)
          for (int v = 0; v < 2; ++v) {
            ff::Stopwatch clock;
            sims[size_t(v)].objective(Z, &g, hess ? &H : nullptr);
            t[hess][v].push_back(1e3 * clock.seconds());
          }
      auto median = [](std::vector<double> x) { std::sort(x.begin(), x.end()); return x[x.size() / 2]; };
      const double g0 = median(t[0][0]), g1 = median(t[0][1]), h0 = median(t[1][0]), h1 = median(t[1][1]);
      std::printf("%d,%s,%ld,%.4f,%.4f,%.3f,%.3f,%.3f,%.3f\n", m, rule.c_str(), sims[1].cubature().size(), g0, g1, g1 / g0, h0, h1,
                  h1 / h0);
      std::fflush(stdout);
    }
  }
  return 0;
}

// How far one fresh Newton iteration is from the machine's limit: the times of its parts (the
// objective's gradient, its Hessian, the Cholesky factorisation of that Hessian) at a deformed
// state (after `steps` steps), against their flops by the structure of elastic_term.cpp (per
// cubature point, 36 N4 for the gradient's Z B_p and stress products, 18 N4^2 for the Hessian's
// block products, N4 = 4 n handles' columns) and (3 N4)^3 / 3 for the factorisation, as a
// percentage of the double-precision peak of this thread: the best of 10 of Eigen's GEMM of two
// 1024 x 1024 matrices (the kernel every product here runs on). Medians of `repeat` timings.
int iteration_flops(ff::modes::BuildSettings s, const ff::geometry::Region& held, const std::vector<int>& ms,
                    const std::vector<std::string>& cubatures, int repeat, int steps) {
  auto median = [](std::vector<double> x) { std::sort(x.begin(), x.end()); return x[x.size() / 2]; };
  std::vector<double> gemm;
  {
    const ff::MatrixX A = ff::MatrixX::Random(1024, 1024), B = ff::MatrixX::Random(1024, 1024);
    ff::MatrixX C(1024, 1024);
    for (int r = 0; r < 10; ++r) {
      ff::Stopwatch clock;
      C.noalias() = A * B;
      gemm.push_back(2.0 * 1024 * 1024 * 1024 / clock.seconds() / 1e9);
    }
  }
  const double peak = *std::max_element(gemm.begin(), gemm.end());  // the best of 10: the peak
  std::printf("m,cubature,cubature_points,gemm_gflops,gradient_ms,gradient_percent_of_peak,hessian_ms,hessian_percent_of_peak,"
              "factor_ms,factor_percent_of_peak,iteration_ms,iteration_percent_of_peak\n");
  for (int m : ms) {
    const ff::modes::ModeSet modes = beam_modes(s, m, cubatures);
    for (const std::string& rule : cubatures) {
      ff::sim::Simulator sim(modes, beam_options(rule));
      sim.add_held(held);
      for (int k = 0; k < steps; ++k) sim.step();
      const ff::sim::HandleMatrix Z = sim.state();
      ff::sim::HandleMatrix g;
      ff::MatrixX H;
      std::vector<double> tg, tgh, tf;
      for (int r = 0; r < repeat; ++r) {
        ff::Stopwatch a;
        sim.objective(Z, &g, nullptr);
        tg.push_back(a.seconds());
        ff::Stopwatch b;
        sim.objective(Z, &g, &H);
        tgh.push_back(b.seconds());
        ff::Stopwatch c;
        const Eigen::LLT<ff::MatrixX> llt(H);
        tf.push_back(c.seconds());
      }
      const double P = double(sim.cubature().size()), N4 = double(Z.cols());
      const double grad_flops = 36 * N4 * P, hess_flops = 18 * N4 * N4 * P, factor_flops = std::pow(3 * N4, 3) / 3;
      const double t_g = median(tg), t_h = std::max(median(tgh) - t_g, 1e-12), t_f = median(tf);
      const auto percent = [&](double flops, double seconds) { return 100 * flops / seconds / 1e9 / peak; };
      std::printf("%d,%s,%ld,%.1f,%.4f,%.1f,%.4f,%.1f,%.4f,%.1f,%.4f,%.1f\n", m, rule.c_str(), long(P), peak, 1e3 * t_g,
                  percent(grad_flops, t_g), 1e3 * t_h, percent(hess_flops, t_h), 1e3 * t_f, percent(factor_flops, t_f),
                  1e3 * (t_g + t_h + t_f), percent(grad_flops + hess_flops + factor_flops, t_g + t_h + t_f));
      std::fflush(stdout);
    }
  }
  return 0;
}

int main(int argc, char** argv) {
  CLI::App app{"ffbench_sim: reduced simulation speed and cubature error on the beam, as CSV"};
  int repeat = 3, steps = 60;
  std::vector<int> ms = {6, 16, 32};
  std::vector<std::string> cubatures = {"fitted", "grid", "full"};
  app.add_option("--repeat", repeat, "runs per configuration (median reported)");
  app.add_option("--steps", steps, "time steps per run");
  app.add_option("--modes", ms, "values of m");
  app.add_option("--cubature", cubatures, "cubature rules: fitted[:max points], grid[:points], full");
  ff::sim::CubatureFitSettings fit;
  app.add_option("--fit-tolerance", fit.tolerance, "fitted cubature: relative force residual to reach");
  app.add_option("--fit-amplitude", fit.amplitude, "fitted cubature: largest training displacement / L");
  app.add_option("--fit-poses", fit.poses, "fitted cubature: training poses (0: automatic)");
  std::string volumetric = "pointwise";
  app.add_option("--volumetric", volumetric, "volumetric term for every rule (pointwise, projected): the same energy as the full-quadrature reference");
  double tolerance = ff::sim::SolverSettings{}.tolerance;
  app.add_option("--tolerance", tolerance, "Newton tolerance (largest point move / L; 0: automatic, 1e-6 for time steps)");
  std::vector<int> qn_pairs = {ff::sim::SolverSettings{}.quasi_newton_pairs};
  app.add_option("--qn-pairs", qn_pairs, "L-BFGS pairs on the kept factorisation (0: plain reuse); several values compare in one run");
  bool no_watchdog = false;
  app.add_flag("--no-watchdog", no_watchdog, "plain backtracking when a full Newton step raises the energy");
  bool stored = false;
  app.add_flag("--stored-cubature", stored, "fit the default rule once per m, as ffbuild stores it, instead of at every run (fit_seconds is then the one fit)");
  bool objective_cost = false;
  app.add_flag("--volumetric-cost", objective_cost,
               "instead of stepping: time one objective evaluation (gradient, and gradient with Hessian) with the pointwise and "
               "the projected volumetric term at the same deformed state, interleaved, and print their ratio (the cost "
               "per Newton step)");
  bool flops = false;
  app.add_flag("--iteration-flops", flops,
               "instead of stepping: time one fresh Newton iteration's parts (gradient, Hessian, factorisation) at a "
               "deformed state and print them as a percentage of this thread's GEMM peak");
  CLI11_PARSE(app, argc, argv);
  ff::logger()->set_level(spdlog::level::warn);
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  ff::modes::BuildSettings s;
  s.input = "box:5x1x1";
  s.material = {5e6, 0.45, 1000};
  const auto held = ff::geometry::Region::half_space({1, 0, 0}, 0.1);
  s.held_regions = {held};
  if (objective_cost) return volumetric_cost(s, held, ms, cubatures, repeat, steps);
  if (flops) return iteration_flops(s, held, ms, cubatures, repeat, steps);
  std::printf("m,cubature,cubature_points,fit_seconds,validation_residual,steps_per_s,newton_per_step,factorizations_per_step,tip_y,tip_error_vs_full_m,qn_pairs\n");
  for (int m : ms) {
    s.modes = m;
    s.complete_clusters = false;
    ff::modes::ModeSet modes = ff::modes::build_modes(s);
    double stored_fit_s = 0;
    if (stored) stored_fit_s = ff::sim::store_fitted_cubature(modes).seconds;
    ff::Points tip(1, 3);
    tip << 5, 0.5, 0.5;
    std::map<int, Eigen::Vector3d> full_tip;  // per solver variant: each row is compared with its own
    struct Row { std::string rule; long used; double fit_s, residual, rate, newton, facs; Eigen::Vector3d x; int pairs; };
    std::vector<Row> results;
    for (const std::string& rule : cubatures)
    for (const int pairs : qn_pairs) {
      const auto colon = rule.find(':');
      std::vector<double> rates;
      double newton = 0, facs = 0;
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      long used = 0;
      double fit_s = 0, residual = 0;
      for (int r = 0; r < repeat; ++r) {
        ff::sim::SimulatorOptions o;
        o.time_step = 1.0 / 60;
        o.gravity = {0, -9.81, 0};
        o.cubature = ff::parse_option<ff::sim::CubatureMethod>(rule.substr(0, colon), "--cubature");
        o.cubature_fit = fit;
        o.solver.volumetric = ff::parse_option<ff::sim::VolumetricMode>(volumetric, "--volumetric");
        o.solver.tolerance = tolerance;
        o.solver.quasi_newton_pairs = pairs;
        o.solver.watchdog = !no_watchdog;
        o.cubature_points = colon == std::string::npos ? 0 : std::stol(rule.substr(colon + 1));
        ff::sim::Simulator sim(modes, o);
        sim.add_held(held);
        const auto sk = sim.skin(tip);
        long it = 0, fa = 0;
        ff::Stopwatch clock;
        for (int k = 0; k < steps; ++k) {
          const auto rep = sim.step();
          it += rep.iterations;
          fa += rep.factorizations;
        }
        rates.push_back(steps / clock.seconds());
        newton = double(it) / steps;
        facs = double(fa) / steps;
        x = sk.positions(sim.state()).row(0).transpose();
        used = sim.cubature().size();
        fit_s = sim.cubature_report().from_mode_file ? stored_fit_s : sim.cubature_report().seconds;
        residual = sim.cubature_report().validation_residual;
      }
      std::sort(rates.begin(), rates.end());
      results.push_back({rule, used, fit_s, residual, rates[rates.size() / 2], newton, facs, x, pairs});
      if (used == modes.quadrature.size()) full_tip[pairs] = x;
    }
    for (const Row& r : results)
      std::printf("%d,%s,%ld,%.3f,%.2e,%.1f,%.2f,%.2f,%.5f,%.3e,%d\n", m, r.rule.c_str(), r.used, r.fit_s, r.residual, r.rate,
                  r.newton, r.facs, r.x.y(), full_tip.count(r.pairs) ? (r.x - full_tip[r.pairs]).norm() : 0.0, r.pairs);
    std::fflush(stdout);
  }
  return 0;
}
