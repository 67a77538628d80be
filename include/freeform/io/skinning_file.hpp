#pragma once
// The compact skinned output of a point-cloud or splat object (docs/formats.md): its rest
// points, which input rows they are, and their handle weights and gradients, once. With the
// trajectory's /frames/z (each frame's handle maps, 12 n numbers) a renderer deforms every
// point itself, on the GPU if it likes:
//   x = X + sum_j W_j Z_j [X; 1],   F = I + sum_j (W_j Z_j[:, :3] + Z_j [X; 1] gradW_j^T),
// in the object's frame, then object_to_world. The weights are stored as 32-bit floats.
#include <string>
#include <vector>

#include "freeform/core/types.hpp"
#include "freeform/modes/skinning_basis.hpp"

namespace freeform::io {

struct SkinningFile {
  std::string input;             ///< the input file whose rows input_index names
  std::string input_hash;        ///< its xxh64, as the mode file has it
  double input_scale = 1;        ///< rest = the file's positions times this
  Points rest;                   ///< P x 3, object frame (m)
  std::vector<int> input_index;  ///< P: the input row of each point
  modes::HandleWeights weights;  ///< W (P x n), grad W (P x 3n)
  Eigen::Matrix4d object_to_world = Eigen::Matrix4d::Identity();
};

/// Writes `f` under a temporary name, moved into place when complete.
void write_skinning_file(const std::string& path, const SkinningFile& f);
/// Reads it back; throws freeform::Error naming the file and dataset for anything inconsistent.
SkinningFile read_skinning_file(const std::string& path);

}  // namespace freeform::io
