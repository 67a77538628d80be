// ffbench_build: per-stage wall time of the build pipeline (docs/benchmarks.md).
//   ffbench_build beam   : the beam of EVALUATION.md at m = 6, 16, 32, 64 (default settings)
//   ffbench_build scale  : a scaling series of quadrature sizes up to about 1e6 points
// Each configuration runs --repeat times; the median of each stage is printed as CSV.
#include <CLI/CLI.hpp>
#include <sys/resource.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>

#include "freeform/freeform.hpp"

namespace ff = freeform;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Row {
  std::map<std::string, std::vector<double>> stage;
  long Q = 0, K = 0, Ka = 0, m = 0;
  double residual = 0, orth = 0;
};

void run(const std::string& label, ff::modes::BuildSettings s, int repeat, const std::string& out_dir, bool header) {
  Row row;
  for (int r = 0; r < repeat; ++r) {
    ff::Stopwatch total;
    ff::modes::ModeSet ms = ff::modes::build_modes(s);
    ff::Stopwatch w;
    const std::string path = out_dir + "/bench_modes.h5";
    ff::io::write_mode_file(ms, path);
    const double write = w.seconds();
    const double all = total.seconds();
    for (const auto& [name, t] : ms.timings) {
      if (name == "eigensolve") {
        row.stage["factor"].push_back(ms.eigen.factor_seconds);
        row.stage["eigensolve"].push_back(t - ms.eigen.factor_seconds);
      } else {
        row.stage[name].push_back(t);
      }
    }
    row.stage["write"].push_back(write);
    row.stage["total"].push_back(all);
    row.Q = ms.quadrature.size();
    row.K = ms.basis.kernels.size();
    row.Ka = ms.active_kernels;
    row.m = ms.weights.cols();
    row.residual = ms.eigen.residuals.maxCoeff();
    row.orth = ms.eigen.orthonormality_error;
    std::filesystem::remove(path);
  }
  const char* stages[] = {"read", "quadrature", "basis", "assembly", "factor", "eigensolve", "driven", "weights", "write", "total"};
  if (header) {
    std::printf("case,m,Q,K,K_active,threads");
    for (const char* st : stages) std::printf(",%s_s", st);
    std::printf(",max_residual,orthonormality_error,peak_rss_mb\n");
  }
  std::printf("%s,%ld,%ld,%ld,%ld,%d", label.c_str(), row.m, row.Q, row.K, row.Ka, int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
  for (const char* st : stages) std::printf(",%.4f", row.stage.count(st) ? median(row.stage[st]) : 0.0);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf(",%.2e,%.2e,%.0f\n", row.residual, row.orth, double(usage.ru_maxrss) / 1024.0);
  std::fflush(stdout);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ffbench_build: per-stage wall time of ffbuild's pipeline, medians over repeats, as CSV"};
  std::string which = "beam", out_dir = std::filesystem::temp_directory_path().string();
  int repeat = 5, threads = 0;
  double max_points = 1.1e6;
  app.add_option("suite", which, "beam or scale")->check(CLI::IsMember({"beam", "scale"}));
  app.add_option("--repeat", repeat, "runs per configuration (median reported)");
  app.add_option("--threads", threads, "worker threads (0: all cores)");
  app.add_option("--max-points", max_points, "largest quadrature size in the scaling series");
  app.add_option("--out-dir", out_dir, "where the mode file of each run is written (then removed)");
  CLI11_PARSE(app, argc, argv);
  ff::logger()->set_level(spdlog::level::warn);
  tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism,
                                  threads > 0 ? size_t(threads) : size_t(tbb::info::default_concurrency()));
  ff::modes::BuildSettings s;
  s.input = "box:5x1x1";
  s.material = {5e6, 0.45, 1000};
  bool header = true;
  if (which == "beam") {
    for (int m : {6, 16, 32, 64}) {
      s.modes = m;
      run("beam_free", s, repeat, out_dir, header);
      header = false;
    }
    s.held_regions = {ff::geometry::Region::half_space({1, 0, 0}, 0.1)};
    for (int m : {6, 16, 32, 64}) {
      s.modes = m;
      run("beam_held", s, repeat, out_dir, false);
    }
  } else {
    s.modes = 32;
    // refine the quadrature alone at the default kernels (h_k = 0.25 m, K = 1127)
    for (double hq : {0.0625, 0.03125, 0.0208333, 0.015625}) {
      s.kernel_spacing = 0.25;
      s.quad_spacing = hq;
      const double Q = (5.0 / hq) * std::pow(1.0 / hq, 2);
      if (Q > max_points) break;
      run("quad_hq_" + std::to_string(hq), s, std::max(1, Q > 2e5 ? 1 : repeat), out_dir, header);
      header = false;
    }
    // refine the quadrature (h_q = h_k / 4) with the kernels: Q grows 8x per halving of h_k
    for (double hk : {0.5, 0.25, 0.177, 0.125, 0.0884, 0.0684}) {
      s.kernel_spacing = hk;
      s.quad_spacing = hk / 4;
      const double Q = (5.0 / s.quad_spacing) * std::pow(1.0 / s.quad_spacing, 2);
      if (Q > max_points) break;
      run("scale_hk_" + std::to_string(hk), s, std::max(1, Q > 2e5 ? 1 : repeat), out_dir, header);
      header = false;
    }
  }
  return 0;
}
