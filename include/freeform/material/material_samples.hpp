#pragma once
// Materials measured at points rather than described by regions: a capture segmented into
// materials, a CT scan's densities, a predicted material field, given as per-point properties
// of the input PLY (material.E_property, ...; docs/config.md). Each quadrature point takes the
// values of its nearest sample; the region overrides then apply on top.
#include <string>

#include "freeform/core/types.hpp"
#include "freeform/material/material.hpp"

namespace freeform::material {

struct MaterialSamples {
  Points points;                   ///< S x 3
  VectorX youngs, poisson, density;  ///< S each, or empty where the base value holds
  bool empty() const { return youngs.size() == 0 && poisson.size() == 0 && density.size() == 0; }
};

/// assign_materials with `samples` between the base and the overrides: base, then the nearest
/// sample's given values, then every override region containing the point.
PointMaterials assign_materials(const Points& points, const Material& base, const std::vector<MaterialOverride>& overrides,
                                const MaterialSamples& samples);

}  // namespace freeform::material
