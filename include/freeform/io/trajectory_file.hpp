#pragma once
// The trajectory file (HDF5, docs/formats.md): written frame by frame in SWMR mode and flushed
// after every frame, so a run killed at any moment leaves every finished frame readable
// (open it with h5py.File(path, "r", swmr=True), or read_trajectory below).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "freeform/core/types.hpp"

namespace freeform::io {

/// An a-posteriori error estimate of a frame's answer (sim/error_estimate.hpp), in the file's terms.
struct EstimateRecord {
  long modes = 0, enlarged_modes = 0;
  double probe_mse = 0, probe_max = 0;  ///< normalized, at the probes (NaN without probes)
  double body_mse = 0, body_max = 0;    ///< normalized, over the body's quadrature points
  double seconds = 0;
  Points probe_error;                   ///< P x 3, world frame
};

struct FrameRecord {
  double time = 0;
  VectorX z;                 ///< 12 n'
  double elastic_energy = 0, kinetic_energy = 0, total_energy = 0;
  int newton_iterations = 0;
  double gradient_norm = 0;
  bool converged = true;
  Points probes;             ///< P x 3 deformed probe positions (P may be 0)
  Points contact_forces;     ///< C x 3: the total force of each contact body (the writer's names) on the object (N, world)
  std::optional<EstimateRecord> estimate;  ///< written when the writer keeps estimates
};

/// What a trajectory holds beyond every run's frames.
struct TrajectoryExtras {
  /// /frames/error_estimate (frames x 7, NaN rows for frames not estimated) and
  /// /probes/estimated_error (frames x P x 3)
  bool error_estimates = false;
  std::string modes_choice;  ///< /meta/modes_choice: how the scene chose m ("" : it did not)
};

class TrajectoryWriter {
public:
  /// Creates `path` (replacing it); `probe_rest` are the probes' rest positions (P x 3).
  /// `method` ("reduced" or "fem") lands in /meta/method; a full-order run has state_size 0.
  /// `contact_names`: the bodies whose force on the object every frame records (/frames/contact_forces,
  /// frames x C x 3, named by the attribute contact_bodies), e.g. "ground", "colliders[0] (arm.obj)".
  TrajectoryWriter(const std::string& path, long state_size, const Points& probe_rest, const std::string& scene_json,
                   const std::string& method = "reduced", const std::vector<std::string>& contact_names = {},
                   const TrajectoryExtras& extras = {});
  ~TrajectoryWriter();
  void append(const FrameRecord& frame);
  long frames() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct Trajectory {
  VectorX time;
  RowMatrixX z;                     ///< frames x 12 n'
  std::vector<RowMatrixX> probes;   ///< per frame, P x 3
  VectorX newton_iterations;
  std::vector<RowMatrixX> contact_forces;  ///< per frame, C x 3 (empty without contact)
  std::vector<std::string> contact_bodies;
  RowMatrixX error_estimate;  ///< frames x 7 (kEstimateColumns), empty when the run kept none
  std::string modes_choice;
};

/// The columns of /frames/error_estimate.
inline constexpr const char* kEstimateColumns =
    "modes, enlarged modes, probe normalized MSE, probe normalized max, body normalized MSE, body normalized max, seconds";

/// Reads a trajectory, also one whose writer was killed (SWMR read).
Trajectory read_trajectory(const std::string& path);

}  // namespace freeform::io
