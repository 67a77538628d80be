#pragma once
// What an object was built from: a box primitive or a file's kind (input_geometry.hpp), named
// as the mode file records it.
#include "freeform/core/option_names.hpp"

namespace freeform::geometry {

enum class InputKind { Box, Mesh, PointCloud, Splats };

}  // namespace freeform::geometry

template <>
struct freeform::OptionNames<freeform::geometry::InputKind> {
  using E = geometry::InputKind;
  static constexpr std::array<std::pair<E, const char*>, 4> names{
      {{E::Box, "box"}, {E::Mesh, "mesh"}, {E::PointCloud, "point cloud"}, {E::Splats, "Gaussian splats"}}};
};
