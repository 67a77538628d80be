#include "freeform/scene/object_estimates.hpp"

#include <cstdio>

#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/core/timer.hpp"
#include "freeform/modes/enlarged_modes.hpp"

namespace freeform::scene {

namespace {
std::string sci(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2e", v);
  return b;
}

/// The m tried for a target: 4, 6, 8, 12, 16, 24, ... (about 1.4x apart), then all of the file's.
std::vector<long> mode_ladder(long file_modes) {
  std::vector<long> out;
  for (long m = 4; m < file_modes; m = (m % 3 == 0) ? m / 3 * 4 : m / 2 * 3) out.push_back(m);
  out.push_back(file_modes);
  return out;
}
}  // namespace

std::string describe(const sim::ErrorEstimate& e) {
  std::string s;
  if (e.probes.points > 0)
    s = "normalized MSE " + sci(e.probes.normalized_mse) + ", max " + sci(e.probes.normalized_max) + " at the " +
        std::to_string(e.probes.points) + " probes; ";
  s += (e.probes.points > 0 ? "" : "normalized MSE / max ") + sci(e.body.normalized_mse) + " / " + sci(e.body.normalized_max) +
       " over the body";
  return s;
}

ObjectEstimates::ObjectEstimates(const modes::ModeSet& file, const SceneObject& object, size_t index, sim::SimulatorOptions options,
                                 const SceneEstimate& settings, long load_steps)
    : file_(file), object_(object), index_(index), options_(options), settings_(settings), load_steps_(load_steps) {
  require(options_.is_static, "error estimates work on static scenes");
  try {
    modes::require_rebuildable(file_);  // before the solve, not after it
  } catch (const Error& e) {
    throw Error("objects[" + std::to_string(index_) + "] (" + object_.modes + "): " + e.what());
  }
}

sim::ErrorEstimate ObjectEstimates::estimate(const sim::Simulator& reduced, const Points& probes) {
  Stopwatch clock;
  const std::string who = "objects[" + std::to_string(index_) + "]";
  const long m = reduced.modes_used();
  const double refinement = settings_.method.kernel_refinement;
  const bool finer = refinement > 1;
  long total = 0;
  try {
    total = sim::enlarged_modes(m, settings_.method, file_.active_kernels, true);
  } catch (const Error& e) {
    throw Error(who + ": " + e.what());
  }
  const long from_rebuild = finer ? total - m : total;  // the finer build's first modes, or the same build's up to total
  if (!more_ || more_->basis.modes() < from_rebuild) {
    // twice the last rebuild at least, so a rising ladder of m rebuilds a few times only
    const long want = std::max(from_rebuild, more_ ? 2 * more_->basis.modes() : from_rebuild);
    try {
      Stopwatch rebuild;
      // the file's own kernels give at most enlarged_modes' cap (ARPACK's margin below them)
      const long cap = std::max<long>(0, file_.active_kernels - 8);
      more_ = modes::rebuild_with_modes(file_, finer ? want : std::min(cap, want), refinement);
      logger()->debug("{}: the enlarged space's rebuild ({} modes, kernels {}x finer) took {:.2f} s", who, more_->basis.modes(),
                      refinement, rebuild.seconds());
    } catch (const Error& e) {
      throw Error(who + " (" + object_.modes + "): " + e.what());
    }
  }
  Stopwatch setup;
  sim::StaticErrorEstimator estimator(modes::enlarged_mode_set(file_, m, *more_, total), m, options_, settings_.method);
  logger()->debug("{}: the enlarged simulator's set-up took {:.2f} s", who, setup.seconds());
  apply_boundary(estimator.enlarged(), object_, file_, index_, false);
  sim::ErrorEstimate e = estimator.estimate(reduced, 1.0, probes);
  e.seconds = clock.seconds();
  return e;
}

ObjectEstimates::Choice ObjectEstimates::choose_modes(const Points& probes) {
  auto log = logger();
  const std::string who = "objects[" + std::to_string(index_) + "]";
  const auto meets = [&](const sim::ErrorEstimate& e) {
    const sim::ErrorMetrics& f = e.probes.points > 0 ? e.probes : e.body;
    return (settings_.target_mse <= 0 || f.normalized_mse <= settings_.target_mse) &&
           (settings_.target_max <= 0 || f.normalized_max <= settings_.target_max);
  };
  std::string target;
  if (settings_.target_mse > 0) target += "normalized MSE <= " + sci(settings_.target_mse);
  if (settings_.target_max > 0) target += std::string(target.empty() ? "" : " and ") + "normalized max <= " + sci(settings_.target_max);
  Choice choice;
  choice.account = "target " + target + (probes.rows() > 0 ? " at the probes" : " over the body") + ";";
  const long file_modes = file_.basis.modes();
  for (long m : mode_ladder(file_modes)) {
    if (sim::enlarged_modes(m, settings_.method, file_.active_kernels, false) <= m) break;  // no larger space to estimate with
    sim::SimulatorOptions opt = options_;
    opt.use_modes = m;
    sim::Simulator trial(file_, opt);
    apply_boundary(trial, object_, file_, index_, false);
    bool converged = true;
    for (long f = 1; f <= load_steps_; ++f) converged = trial.solve_static(double(f) / double(load_steps_)).converged && converged;
    if (!converged) {
      log->warn("{}: m = {}: a load step did not converge; trying more modes", who, m);
      choice.account += " m = " + std::to_string(m) + ": not converged;";
      continue;
    }
    const sim::ErrorEstimate e = estimate(trial, probes);
    log->info("{}: m = {}: estimated {} ({} modes, {:.2f} s){}", who, m, describe(e), e.enlarged_modes, e.seconds,
              meets(e) ? ": meets the target" : "");
    const sim::ErrorMetrics& f = e.probes.points > 0 ? e.probes : e.body;
    choice.account += " m = " + std::to_string(m) + ": " + sci(f.normalized_mse) + " / " + sci(f.normalized_max) + ";";
    if (meets(e)) {
      choice.modes = m;
      choice.estimate = e;
      choice.account += " chose m = " + std::to_string(m);
      return choice;
    }
  }
  throw Error(who + " (" + object_.modes + "): no m of the mode file's " + std::to_string(file_modes) +
              " modes meets the estimate's " + target + " (" + choice.account +
              "); build more modes (ffbuild -m), finer kernels (kernel.spacing), or loosen estimate.target_mse / target_max");
}

}  // namespace freeform::scene
