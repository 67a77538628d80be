// ffbench_locking: two measurements behind docs/locking.md's account of where the reduced
// model's error at nu -> 1/2 comes from.
//   --reference FEM.h5: the best approximation (least squares at the probes) of the FEM's last
//     frame in the LBS space of the first m modes, u = sum_j W_j(X) (A_j X + b_j): the floor no
//     energy, locking-free or not, can go below;
//   --inf-sup: for the locking-free energy's Legendre spaces of degree 0..D, the generalized
//     eigenvalues sigma^2 of S q = sigma^2 G q, S = B K_dev^-1 B^T, B = Phi^T W div, G = Phi^T W Phi,
//     K_dev = the small-strain mu = 1 stiffness (integral of eps : eps) of the same LBS space at
//     rest: sigma^2 in [0, 3] ((tr eps)^2 <= 3 eps : eps); a pressure with small sigma is one the
//     modes cannot produce cheaply, the discrete inf-sup constant is the smallest (Brezzi & Fortin).
#include <algorithm>
#include <cstdio>

#include "cli_common.hpp"

#include "freeform/freeform.hpp"
#include "freeform/version.hpp"
#include "freeform/io/trajectory_file.hpp"
#include "freeform/modes/pressure_space.hpp"
#include "freeform/sim/reduced_model.hpp"

namespace ff = freeform;

namespace {

void best_fit(const ff::modes::ModeSet& ms, const std::string& reference, const std::vector<long>& ms_used, double L) {
  const ff::io::Trajectory fem = ff::io::read_trajectory(reference);
  ff::require(fem.probes.size() >= 2, "'" + reference + "' has fewer than two frames; give an ffref trajectory");
  const ff::Points X = fem.probes.front();  // frame 0 is the rest state (time 0, no load)
  const ff::MatrixX U = fem.probes.back() - fem.probes.front();
  std::printf("m,best_fit_normalized_mse\n");
  for (const long m : ms_used) {
    ff::require(m <= ms.basis.modes(), "--modes " + std::to_string(m) + " exceeds the file's " + std::to_string(ms.basis.modes()));
    // u_p = Z a_p (reduced_model.hpp): each displacement component is fitted by a^T alone
    const ff::sim::SkinnedPoints sp = ff::sim::skin_points(X, ms.basis.evaluate(X, m, false), false);
    const Eigen::ColPivHouseholderQR<ff::MatrixX> qr(sp.a.transpose());
    const ff::MatrixX r = sp.a.transpose() * qr.solve(U) - U;
    std::printf("%ld,%.4e\n", m, r.squaredNorm() / double(X.rows()) / (L * L));
  }
}

void inf_sup(const ff::modes::ModeSet& ms, long m, int max_degree) {
  const ff::Points& X = ms.quadrature.points;
  const ff::VectorX& vol = ms.quadrature.volumes;
  const long P = X.rows();
  // grad u_p = Z B_p (reduced_model.hpp): the coordinate Z(c, i) contributes row c = B_p row i
  const ff::sim::SkinnedPoints sp = ff::sim::skin_points(X, ms.basis.evaluate(X, m, true), true);
  const long n4 = sp.a.rows(), N = 3 * n4;
  // rows of E_q: sqrt(V_q) (eps_xx, eps_yy, eps_zz, sqrt2 eps_xy, sqrt2 eps_xz, sqrt2 eps_yz);
  // K_dev = sum_q E_q^T E_q, accumulated over chunks of points so that no 6P x N matrix is
  // held (745 MB at m = 64 on the beam); D: div u at every point (P x N)
  ff::MatrixX D = ff::MatrixX::Zero(P, N), Kdev = ff::MatrixX::Zero(N, N);
  const long chunk = 1024;
  for (long start = 0; start < P; start += chunk) {
    const long len = std::min(chunk, P - start);
    ff::MatrixX E = ff::MatrixX::Zero(6 * len, N);
    for (long i = 0; i < len; ++i) {
      const long p = start + i;
      const double s = std::sqrt(vol(p));
      for (int c = 0; c < 3; ++c)
        for (long k = 0; k < n4; ++k) {
          Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
          G.row(c) = sp.B.block<1, 3>(k, 3 * p);
          const Eigen::Matrix3d e = 0.5 * (G + G.transpose());
          const long col = c * n4 + k;
          for (int d = 0; d < 3; ++d) E(6 * i + d, col) = s * e(d, d);
          E(6 * i + 3, col) = s * std::sqrt(2.0) * e(0, 1);
          E(6 * i + 4, col) = s * std::sqrt(2.0) * e(0, 2);
          E(6 * i + 5, col) = s * std::sqrt(2.0) * e(1, 2);
          D(p, col) = G(c, c);
        }
    }
    Kdev.selfadjointView<Eigen::Lower>().rankUpdate(E.transpose());
  }
  const Eigen::LLT<ff::MatrixX> K(Kdev);  // reads the lower triangle
  // a rigid motion makes Kdev singular in exact arithmetic; rounding can still leave every pivot
  // positive (a sanitized, non-native build factored it), so tiny pivots count as singular too
  const Eigen::VectorXd pivots = K.matrixLLT().diagonal().cwiseAbs2();
  ff::require(K.info() == Eigen::Success && pivots.minCoeff() > 1e-12 * pivots.maxCoeff(),
              "the modes' small-strain stiffness is singular (free-boundary modes have rigid motions): give a mode file built with held regions");
  const ff::modes::PressureSpace frame =
      ms.pressure.empty() ? ff::modes::pressure_frame(X, vol) : ms.pressure;
  std::printf("m,degree,K,sigma2_min,sigma2_max,sigma2_all\n");
  for (int d = 0; d <= max_degree; ++d) {
    const ff::modes::PressureSpace space = ff::modes::with_degree(frame, d);
    const ff::MatrixX phi = space.evaluate(X);
    const ff::MatrixX B = phi.transpose() * vol.asDiagonal() * D;
    const ff::MatrixX G = phi.transpose() * vol.asDiagonal() * phi;
    const Eigen::GeneralizedSelfAdjointEigenSolver<ff::MatrixX> eig(B * K.solve(B.transpose()), G);
    const ff::VectorX& s2 = eig.eigenvalues();
    std::printf("%ld,%d,%ld,%.3f,%.3f,", m, d, space.size(), s2.minCoeff(), s2.maxCoeff());
    for (long k = s2.size() - 1; k >= 0; --k) std::printf("%s%.3f", k + 1 == s2.size() ? "" : " ", s2(k));
    std::printf("\n");
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ffbench_locking: best approximation of an FEM field in the LBS space, and the pressure spaces' inf-sup spectra"};
  std::string modes_path, reference;
  std::vector<long> ms_used;
  bool infsup = false;
  int max_degree = 4;
  double L = 0;
  ff::cli::CommonFlags flags;
  ff::cli::add_common_flags(app, flags, "ffbench_locking " FREEFORM_VERSION);
  app.add_option("modes", modes_path, "mode file (ffbuild)")->required()->check(CLI::ExistingFile);
  app.add_option("--reference", reference, "FEM trajectory (ffref) of a static scene on this object: print the best fit")->check(CLI::ExistingFile);
  app.add_option("--modes", ms_used, "values of m (first m modes of the file; default: all)");
  app.add_option("--length", L, "L of the normalized MSE (m; 0: the object's longest bounding-box side)");
  app.add_flag("--inf-sup", infsup, "print the Legendre pressure spaces' inf-sup spectra");
  app.add_option("--max-degree", max_degree, "largest pressure degree for --inf-sup")->check(CLI::Range(0, 8));
  if (const auto code = ff::cli::parse(app, argc, argv)) return *code;
  try {
    const auto limit = ff::cli::apply(flags);
    if (reference.empty() && !infsup) {
      std::fprintf(stderr, "[error] nothing to do: give --reference FEM.h5 and/or --inf-sup\n");
      return 2;
    }
    const ff::modes::ModeSet ms = ff::io::read_mode_file(modes_path);
    if (ms_used.empty()) ms_used = {ms.basis.modes()};
    if (L <= 0) L = ms.bounding_length;
    if (!reference.empty()) best_fit(ms, reference, ms_used, L);
    if (infsup)
      for (const long m : ms_used) inf_sup(ms, m, max_degree);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[error] %s\n", e.what());
    return 1;
  }
}
