#pragma once
// A scene object's error estimates (sim/error_estimate.hpp) and the m they choose
// (docs/scene.md, `estimate`). The enlarged spaces come from the object's build run again for
// more modes (modes/enlarged_modes.hpp), once for the largest one asked so far.
#include <optional>
#include <string>

#include "freeform/scene/scene.hpp"

namespace freeform::scene {

class ObjectEstimates {
public:
  /// `options`: the object's simulator options (static); `load_steps`: the scene's.
  ObjectEstimates(const modes::ModeSet& file, const SceneObject& object, size_t index, sim::SimulatorOptions options,
                  const SceneEstimate& settings, long load_steps);

  /// The error of `reduced`'s answer at the full load, at `probes` (rest points) and over the body.
  sim::ErrorEstimate estimate(const sim::Simulator& reduced, const Points& probes);

  struct Choice {
    long modes = 0;
    sim::ErrorEstimate estimate;  ///< of the chosen m's answer
    std::string account;          ///< every m tried and its estimate, for the log and the trajectory
  };
  /// The fewest modes of the file (4, 6, 8, 12, 16, 24, 32, ... and all of them) whose static
  /// answer's estimate meets the targets, each m solved through the scene's load steps. Throws
  /// freeform::Error, saying what the file's modes reach, when none does.
  Choice choose_modes(const Points& probes);

private:
  modes::ModeSet file_;  ///< a copy: the estimate of the last frame comes after the scene's set-up
  SceneObject object_;
  size_t index_;
  sim::SimulatorOptions options_;
  SceneEstimate settings_;
  long load_steps_;
  std::optional<modes::ModeSet> more_;  ///< the rebuild with the most modes asked so far
};

/// "normalized MSE 2.1e-05, max 3.4e-03 at the 3321 probes; 1.9e-05 / 3.1e-03 over the body".
std::string describe(const sim::ErrorEstimate& e);

}  // namespace freeform::scene
